"""The rosbag2 (Jazzy) bag layout with MCAP storage: versions, names, encodings, defaults."""

from __future__ import annotations

from mcap.writer import CompressionType

try:
    from mcap.writer import __version__ as _MCAP_VERSION
except ImportError:  # pragma: no cover
    _MCAP_VERSION = "unknown"

BAG_METADATA_VERSION = 9
METADATA_FILE = "metadata.yaml"
STORAGE_IDENTIFIER = "mcap"
ROS_DISTRO = "jazzy"
PROFILE = "ros2"
SCHEMA_ENCODING = "ros2msg"
MESSAGE_ENCODING = "cdr"
LIBRARY = f"netuav_bag.rosbag2 (mcap-python/{_MCAP_VERSION})"
DEFAULT_CHUNK_SIZE = 768 * 1024  # libmcap McapWriterOptions::chunkSize default
INFINITE_DURATION = (9223372036, 854775807)  # RMW_DURATION_INFINITE
MAGIC = b"\x89MCAP0\r\n"
RECORD_OVERHEAD = 1 + 8 + 2 + 4 + 8 + 8  # opcode, length, channel, seq, log, pub
COMPRESSIONS = {
    "zstd": CompressionType.ZSTD,
    "lz4": CompressionType.LZ4,
    "none": CompressionType.NONE,
    "": CompressionType.NONE,
}
