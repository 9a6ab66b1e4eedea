find_package(GTest REQUIRED)
include(GoogleTest)

add_subdirectory(robot)
add_subdirectory(api)
add_subdirectory(cli)
if(CAST_BUILD_BENCHMARKS)
  add_subdirectory(bench)
endif()
