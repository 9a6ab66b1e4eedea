find_package(fcl 0.7 REQUIRED)

add_library(cast_geometry
  src/triangle_mesh.cpp
  src/triangle_tree.cpp
  src/distance_field.cpp
  src/sphere_model.cpp
  src/exact_distance.cpp)
add_library(cast::geometry ALIAS cast_geometry)
target_include_directories(cast_geometry PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
# FCL stays out of the public headers (exact_distance.hpp uses a pimpl), so it links PRIVATE.
target_link_libraries(cast_geometry
  PUBLIC Eigen3::Eigen
  PRIVATE cast_warnings Threads::Threads fcl)
