# Built and installed into the project's venv by scripts/build_interfaces.sh (run from
# scripts/venv.sh whenever this directory changes); a colcon workspace builds it as is.
cmake_minimum_required(VERSION 3.16)
project(oossim_interfaces)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(std_msgs REQUIRED)
find_package(geometry_msgs REQUIRED)

# every msg/*.msg: adding a message is adding its file
file(GLOB msg_files RELATIVE "${CMAKE_CURRENT_SOURCE_DIR}" CONFIGURE_DEPENDS "msg/*.msg")
list(SORT msg_files)
rosidl_generate_interfaces(${PROJECT_NAME}
  ${msg_files}
  DEPENDENCIES std_msgs geometry_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
