# The clients (clients/): the Python client driven against the real cast-server binary, started
# on 127.0.0.1 with an ephemeral port, and a smoke run of the curl scripts.
find_package(Python3 REQUIRED COMPONENTS Interpreter)

add_test(NAME python_client
  COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/test_cast_client.py)
set_tests_properties(python_client PROPERTIES
  ENVIRONMENT "CAST_SERVER=$<TARGET_FILE:cast-server>" TIMEOUT 900)

# The client with the real COMPAS trees (compas 2.x and 1.x): they need Debian's python3-numpy and
# friends, so Debian's interpreter; the trees are found through CAST_COMPAS_ROOT (.ci/run sets it).
# Without them the script says why and exits 77: ctest reports the test as skipped.
set(CAST_COMPAS_PYTHON /usr/bin/python3 CACHE FILEPATH
    "The Python that has Debian's python3-numpy etc., for the real-COMPAS client tests")
foreach(tree compas2 compas1)
  add_test(NAME python_client_${tree}
    COMMAND ${CAST_COMPAS_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/test_real_compas.py ${tree})
  set_tests_properties(python_client_${tree} PROPERTIES
    ENVIRONMENT "CAST_SERVER=$<TARGET_FILE:cast-server>" SKIP_RETURN_CODE 77 TIMEOUT 600)
endforeach()

add_test(NAME curl_scripts
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/test_curl_scripts.sh $<TARGET_FILE:cast-server>)
set_tests_properties(curl_scripts PROPERTIES TIMEOUT 600)

# compas_fab's robot library cells uploaded and planned for (found in ../shared/robots or
# CAST_ROBOT_LIBRARY; skipped with the reason without them).
add_test(NAME robot_cells
  COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/test_robot_cells.py)
set_tests_properties(robot_cells PROPERTIES
  ENVIRONMENT "CAST_SERVER=$<TARGET_FILE:cast-server>" SKIP_RETURN_CODE 77 TIMEOUT 600)

# Four arms on two bridges (examples/four_robots): uploaded, and two arms sharing a bridge
# planned together.
add_test(NAME four_robots
  COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/test_four_robots.py)
set_tests_properties(four_robots PROPERTIES
  ENVIRONMENT "CAST_SERVER=$<TARGET_FILE:cast-server>" SKIP_RETURN_CODE 77 TIMEOUT 900)

# compas_timber's test model (examples/timber_frame) through the Python client.
add_test(NAME timber_frame_client
  COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/test_timber_frame.py)
set_tests_properties(timber_frame_client PROPERTIES
  ENVIRONMENT "CAST_SERVER=$<TARGET_FILE:cast-server>" SKIP_RETURN_CODE 77 TIMEOUT 300)
