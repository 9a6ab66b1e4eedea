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

# Suites that drive the real cast-server binary over loopback with cpp-httplib's client; the
# server process (and raw connections) are tests/support's, shared with tests/server.
pkg_check_modules(CPP_HTTPLIB_BENCH REQUIRED IMPORTED_TARGET cpp-httplib)
function(cast_server_bench name)
  add_executable(${name} ${name}.cpp)
  target_link_libraries(${name} PRIVATE PkgConfig::CPP_HTTPLIB_BENCH benchmark::benchmark
    nlohmann_json::nlohmann_json Threads::Threads cast_warnings)
  target_compile_definitions(${name} PRIVATE CAST_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    CAST_SERVER="$<TARGET_FILE:cast-server>")
  add_dependencies(${name} cast-server)
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR}/tests)
endfunction()

# Request latencies of the real cast-server on loopback (health, scene creation, plans).
cast_server_bench(bench_server)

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
cast_server_bench(bench_cells)
target_link_libraries(bench_cells PRIVATE cast::common)  # the digests of meshes sent before

# An assembly planned by the real cast-server with 1 and 2 workers (its maneuvers in parallel):
# time, maneuvers per second, speed-up, and whether the trajectories are identical.
cast_server_bench(bench_scale)
