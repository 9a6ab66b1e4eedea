# The clients (clients/): the Python client driven against the real cast-server binary, started
# on 127.0.0.1 with an ephemeral port, and a smoke run of the curl scripts.
find_package(Python3 REQUIRED COMPONENTS Interpreter)

add_test(NAME python_client
  COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/test_cast_client.py)
set_tests_properties(python_client PROPERTIES
  ENVIRONMENT "CAST_SERVER=$<TARGET_FILE:cast-server>" TIMEOUT 900)

add_test(NAME curl_scripts
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/test_curl_scripts.sh $<TARGET_FILE:cast-server>)
set_tests_properties(curl_scripts PROPERTIES TIMEOUT 600)
