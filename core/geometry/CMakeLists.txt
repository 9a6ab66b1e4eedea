find_package(assimp REQUIRED)

add_library(cast_geometry
  src/triangle_mesh.cpp
  src/mesh_import.cpp)
add_library(cast::geometry ALIAS cast_geometry)
target_include_directories(cast_geometry PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(cast_geometry
  PUBLIC Eigen3::Eigen
  PRIVATE assimp::assimp cast_warnings)
