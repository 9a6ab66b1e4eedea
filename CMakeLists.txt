cmake_minimum_required(VERSION 3.25)
project(cast VERSION 0.1.0 LANGUAGES CXX)

# Release unless the caller (or a preset) says otherwise: benchmarks and the demo
# are only meaningful optimized, and the tests run on the same build.
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

find_program(CAST_CCACHE ccache)
if(CAST_CCACHE AND NOT CMAKE_CXX_COMPILER_LAUNCHER)
  set(CMAKE_CXX_COMPILER_LAUNCHER "${CAST_CCACHE}")
endif()

option(CAST_BUILD_TESTS "Build the GoogleTest suite" ON)
option(CAST_BUILD_BENCHMARKS "Build the Google Benchmark suites" ON)
# The fuzz preset (clang): everything instrumented for libFuzzer, with ASan and UBSan.
option(CAST_FUZZ "Build the libFuzzer targets of tests/fuzz (clang only)" OFF)
if(CAST_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "CAST_FUZZ needs clang (the fuzz preset sets it)")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer
                      -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(Threads REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(URDFDOM REQUIRED IMPORTED_TARGET urdfdom tinyxml console_bridge)

# Warnings are errors for our own code only; imported targets are SYSTEM includes.
add_library(cast_warnings INTERFACE)
target_compile_options(cast_warnings INTERFACE -Wall -Wextra -Wpedantic -Wshadow
  -Wnon-virtual-dtor -Wold-style-cast -Wcast-align -Wunused -Woverloaded-virtual
  -Wconversion -Wno-sign-conversion $<$<NOT:$<BOOL:${CAST_FUZZ}>>:-Werror>)

# Where the embedded robot cells live (URDF + collision meshes). CAST_ROBOTS_DIR in the
# environment overrides it at run time, e.g. for an installed copy.
set(CAST_ROBOTS_DIR "${PROJECT_SOURCE_DIR}/meshes/robots")

add_subdirectory(core)
add_subdirectory(api)
add_subdirectory(cli)
# The browser viewer's staged files, served by cast-server at /viewer/ (clients/viewer/).
set(CAST_VIEWER_DIR "${PROJECT_BINARY_DIR}/viewer")
add_subdirectory(clients/viewer)
add_subdirectory(server)

if(CAST_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(CAST_FUZZ)
  add_subdirectory(tests/fuzz)
endif()
