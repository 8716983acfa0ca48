cmake_minimum_required(VERSION 3.10)
project(croprow_ros1)

# demo.sh, run_tests.sh and tools/*.sh are repository tools, not part of the installed package.
#catkin_lint: ignore uninstalled_script

find_package(catkin REQUIRED COMPONENTS
  dynamic_reconfigure
  geometry_msgs
  message_generation
  sensor_msgs
  std_msgs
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

# Live tuning: croprow_ros1.cfg.<Name>Config for dynamic_reconfigure servers in the nodes. The
# cfg scripts are generated from the parameter dataclasses (python -m croprow_ros1.nodes.paramdoc
# --write; test_paramdoc checks them). On Debian 12 the generator and this CMake macro come with
# libdynamic-reconfigure-config-init-mutex-dev (python3-dynamic-reconfigure alone lacks them).
generate_dynamic_reconfigure_options(
  cfg/Controller.cfg
  cfg/RowDetector.cfg
  cfg/RowStateMachine.cfg
)

catkin_package(
  CATKIN_DEPENDS dynamic_reconfigure geometry_msgs message_runtime sensor_msgs std_msgs
)

# pybind11 module croprow_visp_servo (ViSP image-based visual servoing), built into
# ${CATKIN_DEVEL_PREFIX}/${CATKIN_GLOBAL_PYTHON_DESTINATION} and installed beside it.
# catkin_lint cannot see the target that pybind11_add_module() defines in there.
#catkin_lint: ignore undefined_target
include(cmake/visp_servo.cmake)
#catkin_lint: report undefined_target

# The nodes and the croprow CLI (bin/croprow on the PATH of a sourced workspace). In the devel
# space catkin writes relays whose shebang is PYTHON_EXECUTABLE; in the install space it keeps
# `#!/usr/bin/env python3`, which under a plain PATH (systemd, robot_upstart) finds a python
# without numpy/onnxruntime: the install(CODE) below sets the installed shebangs to
# PYTHON_EXECUTABLE itself. Build the install space with -DPYTHON_EXECUTABLE=/path/venv/bin/python
# (or /usr/bin/python3 with the pip packages installed for it); README "Install space".
catkin_install_python(
  PROGRAMS
    scripts/controller_node
    scripts/row_detector_node
    scripts/row_state_machine_node
    scripts/segmentation_node
    scripts/simulator_node
  DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION}
)
catkin_install_python(
  PROGRAMS scripts/croprow
  DESTINATION ${CATKIN_GLOBAL_BIN_DESTINATION}
)
set(CROPROW_INSTALLED_SCRIPTS ${CATKIN_GLOBAL_BIN_DESTINATION}/croprow)
foreach(script controller_node row_detector_node row_state_machine_node segmentation_node
    simulator_node)
  list(APPEND CROPROW_INSTALLED_SCRIPTS ${CATKIN_PACKAGE_BIN_DESTINATION}/${script})
endforeach()
# DESTDIR is read when installing (staged installs, Debian packaging), not at configure time.
#catkin_lint: ignore_once env_var
install(CODE "
  foreach(rel ${CROPROW_INSTALLED_SCRIPTS})
    set(f \"\$ENV{DESTDIR}\${CMAKE_INSTALL_PREFIX}/\${rel}\")
    file(READ \"\${f}\" text)
    string(REGEX REPLACE \"^#![^\\n]*\" \"#!${PYTHON_EXECUTABLE}\" text \"\${text}\")
    file(WRITE \"\${f}\" \"\${text}\")
    message(STATUS \"Shebang #!${PYTHON_EXECUTABLE}: \${f}\")
  endforeach()
")

# models/ (the shipped U-Net: the nodes' and the CLI's default model, found through the share
# directory by croprow_ros1.paths), launch files, parameter files, the rviz view
install(DIRECTORY config launch models rviz
  DESTINATION ${CATKIN_PACKAGE_SHARE_DESTINATION}
)

if(CATKIN_ENABLE_TESTING)
  find_package(rostest REQUIRED)
  file(GLOB CROPROW_ROSTESTS RELATIVE ${PROJECT_SOURCE_DIR} test/rostest/*.test)
  foreach(rostest_file ${CROPROW_ROSTESTS})
    add_rostest(${rostest_file})
  endforeach()
endif()
