cmake_minimum_required(VERSION 3.10)
project(croprow_ros1)

# demo.sh, run_tests.sh and tools/*.sh are repository tools, not part of the installed package.
#catkin_lint: ignore uninstalled_script

find_package(catkin REQUIRED COMPONENTS
  geometry_msgs
  message_generation
  sensor_msgs
  std_msgs
  visualization_msgs
)

# Python package croprow_ros1 (setup.py); the ROS nodes are thin wrappers around it.
catkin_python_setup()

add_message_files(
  FILES
  CropRow.msg
  RowState.msg
)

generate_messages(
  DEPENDENCIES
  std_msgs
)

catkin_package(
  CATKIN_DEPENDS geometry_msgs message_runtime sensor_msgs std_msgs visualization_msgs
)

# pybind11 module croprow_visp_servo (ViSP image-based visual servoing), built into
# ${CATKIN_DEVEL_PREFIX}/${CATKIN_GLOBAL_PYTHON_DESTINATION} and installed beside it.
# catkin_lint cannot see the target that pybind11_add_module() defines in there.
#catkin_lint: ignore undefined_target
include(cmake/visp_servo.cmake)
#catkin_lint: report undefined_target

catkin_install_python(
  PROGRAMS
    scripts/controller_node
    scripts/row_detector_node
    scripts/row_state_machine_node
    scripts/segmentation_node
  DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION}
)

install(DIRECTORY config launch rviz
  DESTINATION ${CATKIN_PACKAGE_SHARE_DESTINATION}
)

if(CATKIN_ENABLE_TESTING)
  find_package(rostest REQUIRED)
  file(GLOB CROPROW_ROSTESTS RELATIVE ${PROJECT_SOURCE_DIR} test/rostest/*.test)
  foreach(rostest_file ${CROPROW_ROSTESTS})
    add_rostest(${rostest_file})
  endforeach()
endif()
