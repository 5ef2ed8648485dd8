<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>netuav_bag</name>
  <version>0.1.0</version>
  <description>Recorder, player and Foxglove bridge of netuav: rosbag2-compatible MCAP bags without rosbag2.</description>
  <maintainer email="netuav@users.noreply.github.com">netuav maintainers</maintainer>
  <license>Apache-2.0</license>

  <!-- foxglove-sdk (PyPI; no rosdep key): the bridge's WebSocket server -->
  <exec_depend>netuav_common</exec_depend>
  <exec_depend>netuav_msgs</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <!-- No rosdep key in rosdistro for mcap, mcap-ros2-support and foxglove-sdk: pip, pinned in ros2_ws/requirements.txt -->
  <test_depend>netuav_testing</test_depend>
  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
