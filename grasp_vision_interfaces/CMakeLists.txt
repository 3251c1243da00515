cmake_minimum_required(VERSION 3.8)
project(grasp_vision_interfaces)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(builtin_interfaces REQUIRED)
find_package(geometry_msgs REQUIRED)
find_package(std_msgs REQUIRED)
find_package(action_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/Contour.msg"
  "msg/CandidateObject.msg"
  "msg/GraspContact.msg"
  "msg/Grasp.msg"
  "msg/GraspCandidates.msg"
  "msg/TactilePad.msg"
  "msg/TactileState.msg"
  "msg/TablePlane.msg"
  "srv/NudgeObject.srv"
  "action/ExecuteGrasp.action"
  DEPENDENCIES builtin_interfaces geometry_msgs std_msgs action_msgs
)

# The Jazzy wheels' exported rosidl_generator_py targets name the include folders of the
# machine the wheels were built on (/opt/python/...). Where such a folder does not exist
# here, use this interpreter's Python and NumPy headers instead (a no-op on a ROS install).
find_package(Python3 REQUIRED COMPONENTS Interpreter Development NumPy)
foreach(dependency builtin_interfaces geometry_msgs std_msgs action_msgs
        unique_identifier_msgs service_msgs)
  set(target "${dependency}::${dependency}__rosidl_generator_py")
  if(TARGET ${target})
    get_target_property(folders ${target} INTERFACE_INCLUDE_DIRECTORIES)
    set(kept "")
    foreach(folder IN LISTS folders)
      if(EXISTS "${folder}" OR folder MATCHES "^\\$<")
        list(APPEND kept "${folder}")
      endif()
    endforeach()
    list(APPEND kept ${Python3_INCLUDE_DIRS} ${Python3_NumPy_INCLUDE_DIRS})
    set_target_properties(${target} PROPERTIES INTERFACE_INCLUDE_DIRECTORIES "${kept}")
  endif()
endforeach()

ament_export_dependencies(rosidl_default_runtime)
ament_package()
