cmake_minimum_required(VERSION 3.8)
project(netuav_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(builtin_interfaces REQUIRED)
find_package(std_msgs REQUIRED)
find_package(geometry_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/UavState.msg"
  "msg/ControlSequence.msg"
  "msg/DelayRecord.msg"
  "msg/GroundDiagnostics.msg"
  "msg/LockstepCommand.msg"
  "msg/LockstepAck.msg"
  DEPENDENCIES builtin_interfaces std_msgs geometry_msgs
)

ament_export_dependencies(rosidl_default_runtime)

if(BUILD_TESTING)
  find_package(ament_cmake_pytest REQUIRED)
  ament_add_pytest_test(test_roundtrip test/test_roundtrip.py TIMEOUT 60)
endif()
ament_package()
