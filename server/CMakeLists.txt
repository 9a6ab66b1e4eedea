# cpp-httplib 0.11.4 (Debian) ships no CMake config: pkg-config `cpp-httplib`. It is linked
# PRIVATE so that no other module sees it; only this module's .cpp files include <httplib.h>.
pkg_check_modules(CPP_HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)

pkg_check_modules(SQLITE3 REQUIRED IMPORTED_TARGET sqlite3)
# libpq (Debian's libpq-dev) for the PostgreSQL store; only sql_postgres.cpp includes it.
pkg_check_modules(LIBPQ REQUIRED IMPORTED_TARGET libpq)

add_library(cast_server_lib
  src/server_options.cpp
  src/robot_catalog.cpp
  src/request_metrics.cpp
  src/reply.cpp
  src/robot_routes.cpp
  src/robot_service.cpp
  src/ids.cpp
  src/blobs.cpp
  src/memory.cpp
  src/sql_sqlite.cpp
  src/sql_postgres.cpp
  src/store.cpp
  src/job_states.cpp
  src/jobs.cpp
  src/scene_service.cpp
  src/shared_maneuvers.cpp
  src/plan_service.cpp
  src/execution_service.cpp
  src/connections.cpp
  src/viewer_files.cpp
  src/http_server.cpp)
add_library(cast::server ALIAS cast_server_lib)
target_include_directories(cast_server_lib PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_compile_definitions(cast_server_lib PRIVATE CAST_VERSION="${PROJECT_VERSION}"
  CAST_MESH_IMPORT="$<TARGET_FILE:cast-mesh-import>" CAST_VIEWER_DIR="${CAST_VIEWER_DIR}")
target_link_libraries(cast_server_lib
  PUBLIC cast::api cast::robot cast::cable
  PRIVATE cast::planning PkgConfig::CPP_HTTPLIB PkgConfig::SQLITE3 PkgConfig::LIBPQ Threads::Threads
          cast_warnings)

add_executable(cast-server src/main.cpp)
target_link_libraries(cast-server PRIVATE cast::server Threads::Threads cast_warnings)
add_dependencies(cast-server cast-mesh-import cast_viewer)
