"""What the writer and the readers of a recording agree on: record names, metadata keys, the
chunk bounds, and the one error class of every reader."""
from __future__ import annotations

from aero_struct.checks import InputError

STATE_TYPE = "aeroharvest_msgs/msg/CommittedState"
METADATA_RECORD = "aeroharvest"          # MCAP metadata record holding the run's information
END_RECORD = "aeroharvest_end"           # written at close: how the recording ended
ROSBAG2_RECORD = "rosbag2"               # written at close: metadata.yaml, as rosbag2 stores it
CUSTOM_PREFIX = "aeroharvest."           # metadata.yaml custom_data keys
ROSBAG2_VERSION = 9

#: A chunk is closed (compressed, written with its message index and flushed to the file) when it
#: holds CHUNK_MESSAGES messages, or spans CHUNK_SIM_TIME of sim time (tau, by publish time), or
#: holds CHUNK_BYTES of uncompressed records, whichever comes first.  A SIGKILL loses the open chunk
#: only.  The strip-theory co-simulation records 6.0 messages per window of 0.2 tau at 2.1 to 2.3
#: ms of wall time per window (benchmarks/cosim.py), so the sim-time bound governs there: 50 tau is
#: 250 windows, 1500 messages, about 0.6 s of wall time; 2500 messages would be about 1 s.
CHUNK_MESSAGES = 2500
CHUNK_SIM_TIME = 50.0
CHUNK_BYTES = 1 << 20
#: Chunk compression, chosen by benchmarks/recording.py on the stream of the 3000-tau strip
#: co-simulation (90026 messages): 4.70 MB with zstd, 5.62 MB with lz4, 11.8 MB uncompressed
#: (10.4 MB from the earlier unchunked writer, which wrote no message index), for about 0.5 us more
#: CPU per message than lz4 (4.9 against 4.5 us; the recorder spends about 45 us per message).
COMPRESSION = "zstd"


class RecordingError(InputError):
    """A recording that cannot be read: missing, not MCAP, truncated inside its header, or corrupt
    (a chunk that fails its CRC or does not decompress, a record that does not parse).

    The message is one line and names the file.  A subclass of aero_struct's InputError, so the
    command line prints it as ``aeroharvest: error: <message>`` and exits 2.  A file that merely
    ends early (a killed recorder) is not an error: it reads up to its last complete chunk.
    """
