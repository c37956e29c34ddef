cmake_minimum_required(VERSION 3.8)
project(knit_interfaces)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(std_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/Status.msg"
  "msg/Topology.msg"
  "msg/YarnArray.msg"
  "msg/Bindings.msg"
  "msg/RestState.msg"
  "msg/YarnState.msg"
  "msg/YarnStateThin.msg"
  "msg/SimDiagnostics.msg"
  "msg/MachineInfo.msg"
  "msg/MachineState.msg"
  "msg/CarriagePass.msg"
  "msg/NeedleOp.msg"
  "msg/RackingChange.msg"
  "msg/CarrierEvent.msg"
  "msg/RowDone.msg"
  "msg/MachineFault.msg"
  "msg/RowRequest.msg"
  "msg/RowCommand.msg"
  "srv/StepN.srv"
  "srv/SetPacing.srv"
  "srv/LoadPattern.srv"
  "srv/SetNextRow.srv"
  DEPENDENCIES std_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
