<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>netuav_system_tests</name>
  <version>0.1.0</version>
  <description>The cross-package tests of netuav: real node graphs over DDS, the scripts, the bags. Installs nothing; `colcon test` runs them.</description>
  <maintainer email="netuav@users.noreply.github.com">netuav maintainers</maintainer>
  <license>Apache-2.0</license>

  <test_depend>netuav_msgs</test_depend>
  <test_depend>netuav_common</test_depend>
  <test_depend>netuav_ground</test_depend>
  <test_depend>netuav_vehicle</test_depend>
  <test_depend>netuav_netem</test_depend>
  <test_depend>netuav_bag</test_depend>
  <test_depend>netuav_sim</test_depend>
  <test_depend>netuav_paper</test_depend>
  <test_depend>netuav_testing</test_depend>
  <test_depend>tf2_msgs</test_depend>
  <test_depend>nav_msgs</test_depend>
  <test_depend>diagnostic_msgs</test_depend>
  <test_depend>rcl_interfaces</test_depend>
  <test_depend>rclpy</test_depend>
  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-yaml</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
