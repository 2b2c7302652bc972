cmake_minimum_required(VERSION 3.8)
project(iajr_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(std_msgs REQUIRED)
find_package(builtin_interfaces REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/EncoderReading.msg"
  "msg/ContactState.msg"
  "msg/PwmCommand.msg"
  "msg/ControllerState.msg"
  "msg/GroundTruth.msg"
  "msg/RawSensors.msg"
  "srv/SetMode.srv"
  "srv/SaveIdentification.srv"
  DEPENDENCIES std_msgs builtin_interfaces
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
