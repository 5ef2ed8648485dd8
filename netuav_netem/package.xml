<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>netuav_netem</name>
  <version>0.1.0</version>
  <description>Delay relay of netuav: per-UAV, per-direction delay and loss models on timestamped topics, type-agnostic.</description>
  <maintainer email="netuav@users.noreply.github.com">netuav maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>netuav_common</exec_depend>
  <exec_depend>netuav_msgs</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <!-- No rosdep key in rosdistro for ns-3 (optional, the ns3 links): pip, pinned in ros2_ws/requirements.txt -->
  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
