"""Recordings: rosbag2-format directories of MCAP files, written and read without ROS.

A recording directory holds ``metadata.yaml`` (rosbag2 format version 9) and ``<dir>_0.mcap``
(profile ``ros2``, ``ros2msg`` schemas with their dependencies, CDR messages; a resumed run continues
the recording in ``<dir>_1.mcap``, ..., see :func:`truncate` and BagWriter(append=True), and every
reader here reads the files in order), written through
mcap's own ``Writer``: chunked, each chunk zstd-compressed with its message index, and at close the
summary (schemas, channels, statistics, chunk and metadata indexes, summary offsets) and footer,
as ``ros2 bag record -s mcap`` writes them.  It opens with ``rosbags`` (``rosbags.rosbag2.Reader``,
``rosbags.highlevel.AnyReader``), with mcap's seeking reader, with Foxglove and with ``ros2 bag``.

Conventions of the files written here (aeroharvest recorder):

* MCAP log time = receive time (ns since the Unix epoch, made non-decreasing); MCAP publish time =
  the message's own sim-time stamp (``header.stamp``, or the value of a ``rosgraph_msgs/Clock``;
  for a message without a stamp, the last Clock value), as ``sec * 1e9 + nanosec`` with tau in the
  seconds field.  Offline analysis uses the latter only.
* A chunk is closed, compressed, written and flushed to the file when it holds 2500 messages or
  spans 50 tau of sim time or holds 1 MiB of records, whichever comes first (:mod:`.conventions`;
  the recorder's ``--chunk-messages`` and ``--chunk-sim-time`` change the first two).  A recorder
  killed with SIGKILL loses the open chunk only: at most 2499 messages and less than 50 tau, on the
  strip-theory co-simulation about 0.6 s of its wall time (250 windows).  Every complete chunk is
  read by the functions here (they stop cleanly at the last one); :func:`repair` writes a
  finalised copy that any MCAP/rosbag2 tool opens.  After a normal close no repair is needed.
* The run's parameters, software version and git commit are in an MCAP metadata record named
  ``aeroharvest`` (written first, before any chunk, so it survives a crash) and in
  ``metadata.yaml`` custom_data under ``aeroharvest.*`` keys.  A preliminary ``metadata.yaml``
  (``aeroharvest.status: recording``) is written at start and replaced at close (``closed``); the
  close also writes the ``aeroharvest_end`` record (how the recording ended) and the ``rosbag2``
  record (metadata.yaml as rosbag2 stores it in the file).
* A file that is not MCAP, ends inside its header, or is corrupt (a chunk that fails its CRC, even
  in the middle of the file): every reader raises :class:`RecordingError`, one line naming the
  file (a subclass of aero_struct's InputError: the command line exits 2 with that line).

Modules: :mod:`.msgdefs` (.msg discovery, schema text, type hashes, QoS), :mod:`.writer`
(:class:`BagWriter`), :mod:`.reader` (the record scan, raw and decoded messages, info, run
information), :mod:`.states` (committed states as arrays), :mod:`.repair`.  None imports rclpy:
message definitions come from the installed ``.msg`` files and decoding uses ``rosbags``'
typestores built from the schemas stored in the file.
"""
from .conventions import STATE_TYPE, RecordingError
from .msgdefs import message_definition, qos_dict
from .reader import (
    RawMessage,
    info,
    mcap_path,
    mcap_paths,
    read_messages,
    read_raw,
    recording_status,
    run_metadata,
)
from .repair import finalise, repair, truncate
from .states import CommittedStates, committed_states
from .writer import BagWriter, sim_stamp_ns

__all__ = [
    "BagWriter", "CommittedStates", "RawMessage", "RecordingError", "STATE_TYPE", "committed_states", "info",
    "finalise", "mcap_path", "mcap_paths", "message_definition", "qos_dict", "read_messages", "read_raw",
    "recording_status", "repair", "run_metadata", "sim_stamp_ns", "truncate",
]
