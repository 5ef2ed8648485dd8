"""The rclpy side of every netuav node, one module per concern (the rest of netuav_common is ROS-free).

* :mod:`~netuav_common.ros.qos`: the QoS of the data topics.
* :mod:`~netuav_common.ros.parameters`: declared parameters with descriptors, validated live.
* :mod:`~netuav_common.ros.lifecycle`: signals, spin, the stop order, and
  :func:`~netuav_common.ros.lifecycle.run_node`, every executable's start-up path.
* :mod:`~netuav_common.ros.clock`: ROS time jumps.
"""
