find_package(fcl 0.7 REQUIRED)
find_package(assimp REQUIRED)

add_library(cast_geometry
  src/triangle_mesh.cpp
  src/mesh_import.cpp
  src/mesh_import_isolated.cpp
  src/triangle_tree.cpp
  src/distance_field.cpp
  src/sphere_model.cpp
  src/exact_distance.cpp)
add_library(cast::geometry ALIAS cast_geometry)
target_include_directories(cast_geometry PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
# FCL and assimp stay out of the public headers (pimpl, memory import), so they link PRIVATE.
target_link_libraries(cast_geometry
  PUBLIC Eigen3::Eigen cast::common
  PRIVATE cast_warnings Threads::Threads fcl assimp::assimp)

# The child of isolated imports (ImportIsolation): cast-server runs it for every mesh file.
add_executable(cast-mesh-import tools/cast_mesh_import.cpp)
target_link_libraries(cast-mesh-import PRIVATE cast::geometry cast_warnings)
