file(GLOB api_test_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
cast_add_test(api_tests SOURCES ${api_test_sources} LIBS cast::api)
target_compile_definitions(api_tests PRIVATE CAST_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
