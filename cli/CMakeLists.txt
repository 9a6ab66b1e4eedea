add_executable(cast
  main.cpp
  arguments.cpp
  robot_commands.cpp
  geometry_commands.cpp
  plan_commands.cpp
  cable_commands.cpp)
target_link_libraries(cast PRIVATE cast::api cast::planning cast::robot cast::cable cast_warnings)
