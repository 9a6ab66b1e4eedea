file(GLOB common_test_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
cast_add_test(common_tests SOURCES ${common_test_sources} LIBS cast::common)
