add_library(cast_api
  src/api_error.cpp
  src/json_parse.cpp
  src/scene_json.cpp
  src/base64.cpp
  src/compas_mesh.cpp
  src/robot_json.cpp
  src/frame_json.cpp
  src/plan_json.cpp
  src/plan_options.cpp
  src/text_list.cpp
  src/streamed_json.cpp
  src/trajectory_formats.cpp
  src/assembly_json.cpp
  src/plots_svg.cpp
  src/execution_json.cpp
  src/robot_upload.cpp
  src/timber_model.cpp
  src/timber_assembly.cpp)
add_library(cast::api ALIAS cast_api)
target_include_directories(cast_api PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(cast_api
  PUBLIC cast::planning cast::robot cast::geometry nlohmann_json::nlohmann_json
  PRIVATE cast_warnings)
