"""netuav_common: helpers more than one netuav package needs (ROS-free)."""
