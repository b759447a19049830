"""What the writer and the readers of a recording agree on: record names, metadata keys and the
error class."""
from __future__ import annotations

STATE_TYPE = "aeroharvest_msgs/msg/CommittedState"
METADATA_RECORD = "aeroharvest"          # MCAP metadata record holding the run's information
END_RECORD = "aeroharvest_end"           # written at close: how the recording ended
CUSTOM_PREFIX = "aeroharvest."           # metadata.yaml custom_data keys
ROSBAG2_VERSION = 9


class BagError(Exception):
    """A recording that cannot be read (missing, not MCAP, corrupt before its end)."""
