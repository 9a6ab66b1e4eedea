file(GLOB planning_test_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
cast_add_test(planning_tests SOURCES ${planning_test_sources} LIBS cast::planning cast_motion_problems)
target_compile_definitions(planning_tests PRIVATE CAST_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
