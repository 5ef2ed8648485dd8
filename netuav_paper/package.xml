<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>netuav_paper</name>
  <version>0.1.0</version>
  <description>The paper's experiments on netuav's in-process simulator: the reproduction, its report, the leaderboard and the Dask studies.</description>
  <maintainer email="netuav@users.noreply.github.com">netuav maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>netuav_common</exec_depend>
  <exec_depend>netuav_ground</exec_depend>
  <exec_depend>netuav_vehicle</exec_depend>
  <exec_depend>netuav_netem</exec_depend>
  <exec_depend>netuav_sim</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <!-- No rosdep key for dask and distributed (no python3-dask, python3-distributed or -pip keys in rosdep/python.yaml):
       pip, pinned in ros2_ws/requirements.txt (reproduce, studies, scripts/sweep.sh) -->
  <test_depend>python3-pytest</test_depend>
  <test_depend>netuav_testing</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
