<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>netuav_testing</name>
  <version>0.1.0</version>
  <description>Test support for the netuav packages' test/, the cross-package tests/ and bench/: the pytest markers for what a test needs of the machine, and a small tmpfs a test mounts. Only tests depend on it (test_depend), so the runtime packages never import pytest.</description>
  <maintainer email="netuav@users.noreply.github.com">netuav maintainers</maintainer>
  <license>Apache-2.0</license>

  <!-- a pytest plugin and helpers: pytest is what this package runs in -->
  <exec_depend>python3-pytest</exec_depend>
  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
