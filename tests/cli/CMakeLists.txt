cast_add_test(cli_tests SOURCES test_cli.cpp LIBS nlohmann_json::nlohmann_json)
target_compile_definitions(cli_tests PRIVATE CAST_CLI="$<TARGET_FILE:cast>"
  CAST_BAR_LAB_URDF="${PROJECT_SOURCE_DIR}/meshes/robots/bar_lab/bar_lab.urdf"
  CAST_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(cli_tests cast)
