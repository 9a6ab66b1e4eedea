add_executable(cast
  main.cpp
  arguments.cpp
  robot_commands.cpp
  geometry_commands.cpp
  plan_commands.cpp
  execution_tables.cpp
  execute_command.cpp
  cable_commands.cpp)
# cpp-httplib for `cast execute` only (execute_command.cpp), linked privately as in server/.
pkg_check_modules(CLI_HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)
target_link_libraries(cast PRIVATE cast::api cast::planning cast::robot cast::cable PkgConfig::CLI_HTTPLIB cast_warnings)
