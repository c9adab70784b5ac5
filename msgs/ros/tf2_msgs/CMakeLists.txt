# The message part of ROS 2's tf2_msgs (geometry2), built from its definition: the PyPI ROS 2
# wheels do not include tf2_msgs. Only TFMessage (what /tf and /tf_static carry); the
# FrameGraph service and LookupTransform action of the full package are left out.
cmake_minimum_required(VERSION 3.16)
project(tf2_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(geometry_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/TFMessage.msg"
  DEPENDENCIES geometry_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
