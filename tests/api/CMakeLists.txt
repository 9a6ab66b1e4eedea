cast_add_test(api_tests SOURCES test_robot_json.cpp LIBS cast::api)
