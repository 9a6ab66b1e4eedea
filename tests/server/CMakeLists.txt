# The real cast-server binary, started per suite on 127.0.0.1 with an ephemeral port and driven
# over HTTP (the client side of cpp-httplib; the tests see no server internals).
pkg_check_modules(CPP_HTTPLIB_CLIENT REQUIRED IMPORTED_TARGET cpp-httplib)
cast_add_test(server_tests SOURCES test_server.cpp
  LIBS PkgConfig::CPP_HTTPLIB_CLIENT nlohmann_json::nlohmann_json Threads::Threads)
target_compile_definitions(server_tests PRIVATE CAST_SERVER="$<TARGET_FILE:cast-server>")
add_dependencies(server_tests cast-server)
