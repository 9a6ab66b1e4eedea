# libFuzzer targets (scripts/fuzz): built only in the fuzz preset (clang, -DCAST_FUZZ=ON), where
# every target of the project is compiled with coverage instrumentation and ASan + UBSan.
function(cast_add_fuzzer name source)
  cmake_parse_arguments(ARG "" "" "LIBS;DEFINITIONS" ${ARGN})
  add_executable(${name} ${source})
  target_link_libraries(${name} PRIVATE ${ARG_LIBS})
  target_compile_definitions(${name} PRIVATE ${ARG_DEFINITIONS}
    CAST_ROBOTS_DIR="${CAST_ROBOTS_DIR}")
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
endfunction()

foreach(format stl obj ply gltf glb)
  string(SUBSTRING ${format} 0 1 first)
  string(TOUPPER ${first} first)
  string(SUBSTRING ${format} 1 -1 rest)
  cast_add_fuzzer(fuzz_mesh_${format} fuzz_mesh_import.cpp LIBS cast::geometry
    DEFINITIONS CAST_FUZZ_FORMAT=k${first}${rest})
endforeach()

foreach(decoder compas_mesh scene plan assembly)
  cast_add_fuzzer(fuzz_${decoder} fuzz_json_decoders.cpp LIBS cast::api
    DEFINITIONS CAST_FUZZ_DECODER="${decoder}")
endforeach()

cast_add_fuzzer(fuzz_urdf fuzz_urdf.cpp LIBS cast::robot)
