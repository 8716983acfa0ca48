# croprow_visp_servo: pybind11 module wrapping the ViSP row-following IBVS (src/visp_servo).
# Included by the top-level CMakeLists.txt after catkin_package(); also works in a plain CMake
# project that sets CATKIN_DEVEL_PREFIX and CATKIN_GLOBAL_PYTHON_DESTINATION.
# Debian 12: libvisp-dev (ViSP 3.5) and pybind11-dev.

set(CROPROW_VISP_SERVO_DIR ${CMAKE_CURRENT_LIST_DIR}/../src/visp_servo)

find_package(VISP REQUIRED COMPONENTS visp_core visp_visual_features)
find_package(pybind11 REQUIRED)

pybind11_add_module(croprow_visp_servo
  ${CROPROW_VISP_SERVO_DIR}/row_servo.cpp
  ${CROPROW_VISP_SERVO_DIR}/bindings.cpp
)
target_compile_features(croprow_visp_servo PRIVATE cxx_std_17)
target_include_directories(croprow_visp_servo PRIVATE ${CROPROW_VISP_SERVO_DIR})
target_include_directories(croprow_visp_servo SYSTEM PRIVATE ${VISP_INCLUDE_DIRS})
target_link_libraries(croprow_visp_servo PRIVATE ${VISP_LIBRARIES})
if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  target_compile_options(croprow_visp_servo PRIVATE -Wall -Wextra)
endif()
set_target_properties(croprow_visp_servo PROPERTIES
  LIBRARY_OUTPUT_DIRECTORY ${CATKIN_DEVEL_PREFIX}/${CATKIN_GLOBAL_PYTHON_DESTINATION}
)

install(TARGETS croprow_visp_servo
  LIBRARY DESTINATION ${CATKIN_GLOBAL_PYTHON_DESTINATION}
)
