"""netuav_common: helpers more than one netuav package needs.

All ROS-free except ``rclpy_node`` (the data QoS and the nodes' main skeleton).
"""
