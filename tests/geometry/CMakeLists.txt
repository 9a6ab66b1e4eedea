file(GLOB geometry_test_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
cast_add_test(geometry_tests SOURCES ${geometry_test_sources} LIBS cast::geometry)
target_compile_definitions(geometry_tests PRIVATE CAST_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
# The isolated import's child, run by test_mesh_import_isolated.cpp.
target_compile_definitions(geometry_tests PRIVATE
  CAST_MESH_IMPORT="$<TARGET_FILE:cast-mesh-import>")
add_dependencies(geometry_tests cast-mesh-import)
