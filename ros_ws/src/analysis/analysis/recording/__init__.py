"""Recordings: rosbag2-format directories with one MCAP file, read (and written) without ROS.

A recording directory holds ``metadata.yaml`` (rosbag2 format version 9) and ``<dir>_0.mcap``
(profile ``ros2``, ``ros2msg`` schemas with their dependencies, CDR messages).  It opens with
``rosbags`` (``rosbags.rosbag2.Reader``, ``rosbags.highlevel.AnyReader``), with the ``mcap`` reader,
with Foxglove and with ``ros2 bag``.  :class:`BagWriter` is what the recorder node uses.

Conventions of the files written here (aeroharvest recorder):

* MCAP log time = receive time (ns since the Unix epoch, made non-decreasing); MCAP publish time =
  the message's own sim-time stamp (``header.stamp``, or the value of a ``rosgraph_msgs/Clock``),
  as ``sec * 1e9 + nanosec`` with tau in the seconds field.  Offline analysis uses the latter only.
* The file is unchunked and flushed after every message, so a recorder killed with SIGKILL leaves
  a file that ends after its last complete record (no summary, no footer).  The readers here stop
  at that point; :func:`repair` writes a finalised copy that any MCAP/rosbag2 tool opens.
* The run's parameters, software version and git commit are in an MCAP metadata record named
  ``aeroharvest`` (written first, so it survives truncation) and in ``metadata.yaml`` custom_data
  under ``aeroharvest.*`` keys.  A preliminary ``metadata.yaml`` (``aeroharvest.status: recording``)
  is written at start and replaced at close (``closed``).

Modules: msgdefs (.msg discovery, schema text, type hashes, QoS), writer (BagWriter), reader
(the record scan, raw and decoded messages, info, run information), states (committed states as
arrays), repair.  None imports rclpy: message definitions come from the ``.msg`` files installed under
``<prefix>/share/<package>/msg`` and decoding uses ``rosbags``' typestore built from the schemas
stored in the file.
"""
from .conventions import STATE_TYPE, BagError
from .msgdefs import message_definition, qos_dict
from .reader import RawMessage, info, mcap_path, read_messages, read_raw, run_metadata
from .repair import repair
from .states import CommittedStates, committed_states
from .writer import BagWriter, sim_stamp_ns

__all__ = [
    "BagError", "BagWriter", "CommittedStates", "RawMessage", "STATE_TYPE", "committed_states", "info",
    "mcap_path", "message_definition", "qos_dict", "read_messages", "read_raw", "repair", "run_metadata",
    "sim_stamp_ns",
]
