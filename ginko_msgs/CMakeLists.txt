cmake_minimum_required(VERSION 3.8)
project(ginko_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(std_msgs REQUIRED)
find_package(builtin_interfaces REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/Configuration.msg"
  "msg/ActionCommand.msg"
  "msg/ExecutedAction.msg"
  "msg/Experience.msg"
  "msg/Box.msg"
  "msg/CharacteristicRegion.msg"
  "msg/Model.msg"
  "msg/PlanStep.msg"
  "msg/MonitorEvent.msg"
  "msg/AssistanceRequest.msg"
  "msg/WorldObstacle.msg"
  "msg/ActivePlan.msg"
  "msg/LearnerStatus.msg"
  "srv/Plan.srv"
  "srv/Classify.srv"
  "srv/GetModel.srv"
  "srv/Relearn.srv"
  "srv/Reset.srv"
  "srv/GetWorld.srv"
  "srv/ExecuteAction.srv"
  "srv/Assist.srv"
  "action/NavigateToRegion.action"
  DEPENDENCIES std_msgs builtin_interfaces
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
