# The real cast-server binary, started per suite on 127.0.0.1 with an ephemeral port and a fresh
# data directory, driven over HTTP (the client side of cpp-httplib; the tests see no server
# internals), except test_store.cpp, which checks the storage layer (server/src) directly.
# server_process.hpp holds the child process and the shared client helpers.
pkg_check_modules(CPP_HTTPLIB_CLIENT REQUIRED IMPORTED_TARGET cpp-httplib)
pkg_check_modules(SQLITE3_CLIENT REQUIRED IMPORTED_TARGET sqlite3)
file(GLOB server_test_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
cast_add_test(server_tests SOURCES ${server_test_sources}
  LIBS cast::server PkgConfig::CPP_HTTPLIB_CLIENT PkgConfig::SQLITE3_CLIENT nlohmann_json::nlohmann_json
  Threads::Threads)
target_include_directories(server_tests PRIVATE ${PROJECT_SOURCE_DIR}/server/src)
# `cast execute` (the CLI) is driven against the server too: it is the cell side of executions.
target_compile_definitions(server_tests PRIVATE CAST_SERVER="$<TARGET_FILE:cast-server>"
  CAST_CLI="$<TARGET_FILE:cast>" CAST_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(server_tests cast-server cast)
