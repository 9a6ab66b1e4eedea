file(GLOB robot_test_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
cast_add_test(robot_tests SOURCES ${robot_test_sources})

# The committed bar_lab files must be exactly what the generator writes.
add_test(NAME bar_lab_generated_files_are_current
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/check_bar_lab_generated.sh
          ${PROJECT_SOURCE_DIR}/meshes/robots/bar_lab)
