"""rosbag2 (ROS 2 Jazzy) bag directories with MCAP storage, without rclpy.

The public API is here; the modules hold one part each: :mod:`.layout` (versions, names,
encodings), :mod:`.yaml_text`, :mod:`.qos`, :mod:`.metadata` (metadata.yaml), :mod:`.mcap_file`
(one MCAP file on disk), :mod:`.writer`, :mod:`.scan` (crash-tolerant record scanning),
:mod:`.reader` and :mod:`.recovery`.

A bag is ``<bag_dir>/metadata.yaml`` plus ``<bag_dir>/<bag_dir name>_0.mcap``.

Layout facts and the rosbag2 sources they were matched against (ros2/rosbag2):

* rosbag2_storage_mcap/src/mcap_storage.cpp
  - MCAP header profile ``"ros2"`` (``McapWriterOptions("ros2")``); the
    library string is not set by rosbag2 (free-form), ours names this package.
  - default writer options of the plugin: chunked, default chunk size
    (libmcap: 768 KiB), ``compression = None``, ``noChunkCRC = true``; preset
    ``zstd_fast`` = zstd chunks.  Both are rosbag2 layouts; we default to
    zstd chunks (with CRCs, which every reader accepts) and also offer
    ``"none"`` and ``"lz4"``.
  - ``create_topic``: one Schema per type, ``name`` = the type
    (``pkg/msg/Type``), ``encoding`` = the definition's encoding
    (``ros2msg``), ``data`` = the full concatenated definition (see
    msg_definitions.py); one Channel per topic, ``message_encoding`` = the
    serialization format (``cdr``), metadata ``offered_qos_profiles`` (the
    QoS list serialized with ``YAML::Dump``) and ``topic_type_hash``
    (``RIHS01_...``).
  - ``write``: Message ``log_time`` = receive time (ns), ``publish_time`` =
    send time (ns), ``sequence`` (we use a per-channel counter).
  - ``update_metadata`` (called by the SequentialWriter on close): a Metadata
    record named ``rosbag2`` with key ``serialized_metadata`` =
    ``YAML::Dump`` of the BagMetadata node.  ``read_metadata`` uses its
    ``version`` to decode the channels' QoS strings and assumes version 8
    when it is absent, which fails on version-9 enum strings; so we write it.
  - ``read_metadata``: message/topic counts come from the Statistics record
    (summary), so a complete file must have one.
* rosbag2_storage/include/rosbag2_storage/yaml.hpp (version >= 9)
  - BagMetadata keys, in emit order: version, storage_identifier, duration
    {nanoseconds}, starting_time {nanoseconds_since_epoch}, message_count,
    topics_with_message_count [{topic_metadata {name, type,
    serialization_format, offered_qos_profiles, type_description_hash},
    message_count}], compression_format, compression_mode,
    relative_file_paths, files [{path, starting_time, duration,
    message_count}], custom_data, ros_distro.
  - version >= 9: ``offered_qos_profiles`` in metadata.yaml is a YAML
    sequence of profiles (before 9 it was a string).
* rosbag2_storage/src/rosbag2_storage/qos.cpp
  - a profile encodes as history, depth, reliability, durability, deadline
    {sec, nsec}, lifespan {sec, nsec}, liveliness, liveliness_lease_duration
    {sec, nsec}, avoid_ros_namespace_conventions; for version 9 the policies
    are the rmw ``*_to_str`` strings (``keep_last``, ``reliable``,
    ``volatile``, ``automatic``, ...; ``unknown`` for UNKNOWN); channel
    metadata holds ``YAML::Dump`` of the sequence.  Infinite durations are
    rmw's RMW_DURATION_INFINITE {9223372036, 854775807}.
* rosbag2_storage/src/rosbag2_storage/metadata_io.cpp: metadata.yaml is the
  BagMetadata node under the key ``rosbag2_bagfile_information``.
* MCAP spec, ros2 profile: message_encoding ``cdr``, schema encoding
  ``ros2msg``, channel metadata ``offered_qos_profiles`` required.

YAML is emitted by hand in yaml-cpp's block style (sequences indented under
their key, ``~`` for an empty custom_data, ``""`` for empty strings) so the
files look like the ones ``ros2 bag record`` writes; any YAML parser reads it.
"""

from .layout import BAG_METADATA_VERSION, DEFAULT_CHUNK_SIZE, INFINITE_DURATION, METADATA_FILE
from .metadata import EXPERIMENT_KEY, INCOMPLETE_KEY, incomplete_reason
from .qos import QosProfile, dump_offered_qos, offered_qos_yaml, parse_offered_qos
from .reader import Rosbag2McapReader, TopicInfo
from .recovery import RecoveryReport, recover_bag
from .writer import BagWriteError, Rosbag2McapWriter

__all__ = [
    "BAG_METADATA_VERSION",
    "EXPERIMENT_KEY",
    "INCOMPLETE_KEY",
    "BagWriteError",
    "DEFAULT_CHUNK_SIZE",
    "INFINITE_DURATION",
    "METADATA_FILE",
    "QosProfile",
    "RecoveryReport",
    "Rosbag2McapReader",
    "Rosbag2McapWriter",
    "TopicInfo",
    "dump_offered_qos",
    "incomplete_reason",
    "offered_qos_yaml",
    "parse_offered_qos",
    "recover_bag",
]
