<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>netuav_vehicle</name>
  <version>0.1.0</version>
  <description>Vehicle node of netuav: pybullet quadrotor dynamics, cascaded PID control and the uplink input buffer.</description>
  <maintainer email="netuav@users.noreply.github.com">netuav maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>netuav_common</exec_depend>
  <exec_depend>netuav_msgs</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>tf2_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-pybullet-pip</exec_depend>
  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
