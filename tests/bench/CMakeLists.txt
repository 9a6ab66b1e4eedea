find_package(benchmark REQUIRED)

# One executable per suite: bench_<suite>, run by scripts/bench [suite].
add_executable(bench_kinematics bench_kinematics.cpp)
target_link_libraries(bench_kinematics PRIVATE cast::robot benchmark::benchmark cast_warnings)

add_executable(bench_geometry bench_geometry.cpp)
target_link_libraries(bench_geometry PRIVATE cast::api benchmark::benchmark cast_warnings)
target_compile_definitions(bench_geometry PRIVATE CAST_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

# The seed's state and motion checks against what they replaced.
add_executable(bench_checks bench_checks.cpp)
target_link_libraries(bench_checks PRIVATE cast::api cast::planning benchmark::benchmark
  cast_warnings)
target_compile_definitions(bench_checks PRIVATE CAST_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

add_executable(bench_optimizer bench_optimizer.cpp)
target_link_libraries(bench_optimizer PRIVATE cast::api cast::planning benchmark::benchmark
  cast_warnings)
target_compile_definitions(bench_optimizer PRIVATE CAST_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

# The graph suite also times the internal solver pieces (cast::graph_internal).
add_executable(bench_graph bench_graph.cpp)
target_link_libraries(bench_graph PRIVATE cast::graph cast::graph_internal benchmark::benchmark
  cast_warnings)

# The pipeline against an OMPL baseline on the post-and-lintel assembly (about 2 minutes).
add_executable(bench_pipeline bench_pipeline.cpp)
target_link_libraries(bench_pipeline PRIVATE cast::api cast::planning benchmark::benchmark
  cast_warnings)
target_compile_definitions(bench_pipeline PRIVATE CAST_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

# Request latencies of the real cast-server on loopback (health, scene creation, plans).
pkg_check_modules(CPP_HTTPLIB_BENCH REQUIRED IMPORTED_TARGET cpp-httplib)
add_executable(bench_server bench_server.cpp)
target_link_libraries(bench_server PRIVATE PkgConfig::CPP_HTTPLIB_BENCH benchmark::benchmark
  nlohmann_json::nlohmann_json Threads::Threads cast_warnings)
target_compile_definitions(bench_server PRIVATE CAST_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  CAST_SERVER="$<TARGET_FILE:cast-server>")
add_dependencies(bench_server cast-server)
# The server process and raw connections are tests/support's, shared with tests/server.
target_include_directories(bench_server PRIVATE ${PROJECT_SOURCE_DIR}/tests)

# The pipeline and the OMPL baseline on generated problems (six scene families, 108 problems;
# tests/support/motion_problems.hpp), each certified plan re-checked independently.
add_executable(bench_motion bench_motion.cpp)
target_link_libraries(bench_motion PRIVATE cast_motion_problems benchmark::benchmark cast_warnings)

# The cable networks' ablation (trains 18 models on scripts/cable's data, then times them).
add_executable(bench_cable bench_cable.cpp)
target_link_libraries(bench_cable PRIVATE cast::cable benchmark::benchmark cast_warnings)
target_compile_definitions(bench_cable PRIVATE CAST_BINARY_DIR="${PROJECT_BINARY_DIR}")

# Execution: the incremental estimator's update against a warm-started batch re-solve.
add_executable(bench_execution bench_execution.cpp)
target_link_libraries(bench_execution PRIVATE cast::api cast::planning cast_motion_problems
  benchmark::benchmark cast_warnings)
target_compile_definitions(bench_execution PRIVATE CAST_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

# The certificate with and without the cables on the example plan.
add_executable(bench_certification bench_certification.cpp)
target_link_libraries(bench_certification PRIVATE cast::api cast::planning benchmark::benchmark
  cast_warnings)
target_compile_definitions(bench_certification PRIVATE CAST_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

# Cells uploaded to the real cast-server and planned for (bar_lab, the robot library's cells,
# the four-robot cell): upload-to-ready cold and cached, spheres, pairs, plan times.
add_executable(bench_cells bench_cells.cpp)
target_link_libraries(bench_cells PRIVATE PkgConfig::CPP_HTTPLIB_BENCH benchmark::benchmark
  nlohmann_json::nlohmann_json Threads::Threads Eigen3::Eigen cast_warnings)
target_compile_definitions(bench_cells PRIVATE CAST_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  CAST_SERVER="$<TARGET_FILE:cast-server>")
add_dependencies(bench_cells cast-server)
target_include_directories(bench_cells PRIVATE ${PROJECT_SOURCE_DIR}/tests)
