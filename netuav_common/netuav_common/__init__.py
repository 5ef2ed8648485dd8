"""netuav_common: helpers more than one netuav package needs.

All ROS-free except the ``ros`` package (the nodes' QoS, parameters, lifecycle and clock).
"""
