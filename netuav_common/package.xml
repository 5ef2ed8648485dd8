<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>netuav_common</name>
  <version>0.1.0</version>
  <description>Small helpers shared by the netuav packages: delay rounding, parameter reading and flattening, array checks, and the console-script skeleton of the relay and vehicle nodes.</description>
  <maintainer email="netuav@users.noreply.github.com">netuav maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>netuav_msgs</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
