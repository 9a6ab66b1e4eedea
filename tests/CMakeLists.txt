find_package(GTest REQUIRED)
include(GoogleTest)

# Header-only helpers shared by every test (finite differences, fixtures).
add_library(cast_test_support INTERFACE)
target_include_directories(cast_test_support INTERFACE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(cast_test_support INTERFACE cast::robot GTest::gtest GTest::gtest_main)

# Generated motion problems (scene families, start/goal pairs) and an independent dense mesh
# check of trajectories, shared by the planner tests and the motion benchmark.
add_library(cast_motion_problems STATIC support/motion_problems.cpp)
target_include_directories(cast_motion_problems PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(cast_motion_problems PUBLIC cast::planning PRIVATE cast_warnings)

# cast_add_test(NAME SOURCES... LIBS ...): one GoogleTest binary per module, each test case
# registered with ctest so that `ctest -j` runs them in parallel. Modules list their test
# sources with file(GLOB CONFIGURE_DEPENDS test_*.cpp): a new test file needs no CMake edit.
function(cast_add_test name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE cast_test_support cast_warnings ${ARG_LIBS})
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60)
endfunction()

add_subdirectory(common)
add_subdirectory(geometry)
add_subdirectory(graph)
add_subdirectory(gp)
add_subdirectory(robot)
add_subdirectory(cable)
add_subdirectory(costs)
add_subdirectory(planning)
add_subdirectory(api)
add_subdirectory(cli)
add_subdirectory(server)
add_subdirectory(clients)
add_subdirectory(viewer)
add_subdirectory(examples)
if(CAST_BUILD_BENCHMARKS)
  add_subdirectory(bench)
endif()
