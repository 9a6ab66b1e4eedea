# The post-and-lintel example (examples/post_and_lintel): the committed files must be exactly
# what its generator writes, and their geometry must match ROBOT.md.
find_package(Python3 REQUIRED COMPONENTS Interpreter)

add_test(NAME post_and_lintel_generated_files_are_current
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/check_post_and_lintel_generated.sh ${PROJECT_SOURCE_DIR})

add_test(NAME post_and_lintel_geometry
  COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/check_post_and_lintel_geometry.py
          ${PROJECT_SOURCE_DIR})

# The four-robot cell (examples/four_robots): the committed URDF is what its generator writes.
add_test(NAME four_robots_generated_file_is_current
  COMMAND bash -c "out=$(mktemp -d) && '${Python3_EXECUTABLE}' '${PROJECT_SOURCE_DIR}/examples/four_robots/generate.py' \"$out\" && diff \"$out/four_robots.urdf\" '${PROJECT_SOURCE_DIR}/examples/four_robots/four_robots.urdf'; status=$?; rm -rf \"$out\"; exit $status")

# The timber frame (examples/timber_frame): the committed assembly is what `cast assembly
# from-timber` writes for the committed compas_timber model.
add_test(NAME timber_frame_assembly_is_current
  COMMAND bash -c "out=$(mktemp) && '$<TARGET_FILE:cast>' assembly from-timber '${PROJECT_SOURCE_DIR}/examples/timber_frame/model.json' --out \"$out\" 2>/dev/null && diff -q \"$out\" '${PROJECT_SOURCE_DIR}/examples/timber_frame/assembly.json'; status=$?; rm -f \"$out\"; exit $status")
