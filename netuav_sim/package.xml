<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>netuav_sim</name>
  <version>0.1.0</version>
  <description>Scenarios, the in-process closed-loop simulator, the graph launcher and bag evaluation of netuav.</description>
  <maintainer email="netuav@users.noreply.github.com">netuav maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>netuav_common</exec_depend>
  <exec_depend>netuav_msgs</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>netuav_ground</exec_depend>
  <exec_depend>netuav_vehicle</exec_depend>
  <exec_depend>netuav_netem</exec_depend>
  <exec_depend>netuav_bag</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <!-- No rosdep key in rosdistro for mcap-ros2-support: pip, pinned in ros2_ws/requirements.txt -->
  <test_depend>netuav_testing</test_depend>
  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
