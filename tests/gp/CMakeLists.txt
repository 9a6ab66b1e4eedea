file(GLOB gp_test_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
cast_add_test(gp_tests SOURCES ${gp_test_sources} LIBS cast::gp)
