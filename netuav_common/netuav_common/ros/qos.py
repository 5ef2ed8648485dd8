"""The QoS of every netuav data topic.

Reliable and volatile, so any publisher matches any reader; only the depth
differs between publishers (10) and the readers' input queues.
"""

from __future__ import annotations

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

__all__ = ["DATA_QOS", "KEEP_ALL_QOS", "reliable_qos"]


def reliable_qos(depth: int) -> QoSProfile:
    """Reliable, volatile, keep-last ``depth``: the QoS of every netuav data topic.

    Parameters
    ----------
    depth : int
        History depth (publishers: 10; input queues deeper, see each node).

    Returns
    -------
    QoSProfile
    """
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth, reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.VOLATILE)


DATA_QOS = reliable_qos(10)

#: Reliable, volatile, keep-all: nothing a writer sent is dropped for a slow reader; the writer waits instead.
KEEP_ALL_QOS = QoSProfile(history=HistoryPolicy.KEEP_ALL, reliability=ReliabilityPolicy.RELIABLE,
                          durability=DurabilityPolicy.VOLATILE)
