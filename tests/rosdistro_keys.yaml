# rosdep keys and Jazzy packages the package.xml files use, checked by hand against
# github.com/ros/rosdistro at the commit below (rosdep/python.yaml, rosdep/base.yaml,
# jazzy/distribution.yaml). tests/test_manifests.py checks every package.xml against this list.
# Looked up and not found there (so pip from ros2_ws/requirements.txt, said in the README):
# python3-osqp(-pip), python3-mcap(-pip), python3-mcap-ros2-support(-pip), python3-foxglove-sdk-pip,
# python3-pybullet (python3-pybullet-pip exists and is used), python3-dask(-pip), python3-distributed(-pip).
rosdistro_commit: 8468e88ccd523427f9131e39d2af0938f1c298b2
rosdep:  # rosdep/python.yaml
  - python3-matplotlib
  - python3-numpy
  - python3-pybullet-pip
  - python3-pytest
  - python3-scipy
  - python3-yaml
jazzy:  # packages released in jazzy/distribution.yaml
  - ament_cmake
  - ament_cmake_pytest
  - builtin_interfaces
  - diagnostic_msgs
  - geometry_msgs
  - nav_msgs
  - rcl_interfaces
  - rclpy
  - rosgraph_msgs
  - rosidl_default_generators
  - rosidl_default_runtime
  - std_msgs
  - tf2_msgs  # built in the workspace from ros2/geometry2 (ros2_ws/vendor/tf2_msgs) where no system ROS has it
  - visualization_msgs
