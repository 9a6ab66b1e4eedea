add_library(cast_robot
  src/robot_model.cpp
  src/urdf_loader.cpp
  src/kinematics.cpp
  src/builtin_robots.cpp
  src/robot_spheres.cpp
  src/self_collision_pairs.cpp
  src/motion_bounds.cpp)
add_library(cast::robot ALIAS cast_robot)
target_include_directories(cast_robot PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(cast_robot
  PUBLIC Eigen3::Eigen cast::geometry
  PRIVATE PkgConfig::URDFDOM cast_warnings)
target_compile_definitions(cast_robot PRIVATE CAST_ROBOTS_DIR="${CAST_ROBOTS_DIR}")
