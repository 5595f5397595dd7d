cmake_minimum_required(VERSION 3.16)
project(soft_arm_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(std_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/RodState.msg"
  "msg/Target.msg"
  "msg/OuterLoopCommand.msg"
  "msg/Actuation.msg"
  "msg/SimEvent.msg"
  "msg/MocapMarkers.msg"
  "msg/StateEstimate.msg"
  DEPENDENCIES std_msgs
)

# The PyPI wheels of std_msgs, builtin_interfaces, ... export
# <pkg>__rosidl_generator_py targets whose include dirs point at the Python of the
# machine the wheels were built on (/opt/python/...). Repoint any such missing
# directory at this machine's Python and NumPy headers. On an official ROS install
# every path exists, so this loop changes nothing there.
find_package(Python3 REQUIRED COMPONENTS Interpreter Development NumPy)
get_directory_property(_soft_arm_imported IMPORTED_TARGETS)
foreach(_target IN LISTS _soft_arm_imported)
  if(_target MATCHES "__rosidl_generator_py$")
    get_target_property(_dirs ${_target} INTERFACE_INCLUDE_DIRECTORIES)
    set(_missing FALSE)
    foreach(_dir IN LISTS _dirs)
      if(NOT EXISTS "${_dir}")
        set(_missing TRUE)
      endif()
    endforeach()
    if(_missing)
      set_target_properties(${_target} PROPERTIES
        INTERFACE_INCLUDE_DIRECTORIES "${Python3_INCLUDE_DIRS};${Python3_NumPy_INCLUDE_DIRS}")
    endif()
  endif()
endforeach()

ament_export_dependencies(rosidl_default_runtime)
ament_package()
