<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>netuav_ground</name>
  <version>0.1.0</version>
  <description>Ground station of netuav: joint MPC over all UAVs (OSQP) with linear and LS-SVR downlink delay compensation.</description>
  <maintainer email="netuav@users.noreply.github.com">netuav maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>netuav_common</exec_depend>
  <exec_depend>netuav_msgs</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <!-- No rosdep key in rosdistro for osqp: pip, pinned in ros2_ws/requirements.txt -->
  <test_depend>python3-pytest</test_depend>
  <test_depend>netuav_vehicle</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
