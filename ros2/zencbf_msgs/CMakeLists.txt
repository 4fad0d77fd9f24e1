cmake_minimum_required(VERSION 3.8)
project(zencbf_msgs)

# msg/ is a link to schemas/msg/zencbf_msgs: the definitions zencbf computes its type
# hashes from are the ones this package generates code from.
find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(std_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/FilterRecord.msg"
  "msg/StaticMap.msg"
  "msg/WorldEvent.msg"
  DEPENDENCIES std_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
