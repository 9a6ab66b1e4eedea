# SuiteSparse 5.x ships no CMake config: find CHOLMOD's header and library directly.
find_path(CHOLMOD_INCLUDE_DIR cholmod.h PATH_SUFFIXES suitesparse REQUIRED)
find_library(CHOLMOD_LIBRARY cholmod REQUIRED)
find_library(SUITESPARSE_CONFIG_LIBRARY suitesparseconfig REQUIRED)

add_library(cast_graph
  src/noise_model.cpp
  src/factor.cpp
  src/factor_graph.cpp
  src/optimizer.cpp
  src/block_system.cpp
  src/linearizer.cpp
  src/cholmod_solver.cpp
  src/block_tridiagonal_solver.cpp
  src/incremental_solver.cpp
  src/worker_team.cpp)
add_library(cast::graph ALIAS cast_graph)
target_include_directories(cast_graph PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
  PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
# CHOLMOD stays out of the public headers (the solver lives behind src/linear_solver.hpp), so it
# links PRIVATE; its headers are SYSTEM so that -Werror applies to our code only.
target_include_directories(cast_graph SYSTEM PRIVATE ${CHOLMOD_INCLUDE_DIR})
target_link_libraries(cast_graph
  PUBLIC Eigen3::Eigen cast::common
  PRIVATE cast_warnings Threads::Threads ${CHOLMOD_LIBRARY} ${SUITESPARSE_CONFIG_LIBRARY})

# The internal solver interface, for the graph tests and benchmarks only (not installed API).
add_library(cast_graph_internal INTERFACE)
add_library(cast::graph_internal ALIAS cast_graph_internal)
target_include_directories(cast_graph_internal INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(cast_graph_internal INTERFACE cast_graph)
