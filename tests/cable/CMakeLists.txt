file(GLOB cable_test_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
cast_add_test(cable_tests SOURCES ${cable_test_sources} LIBS cast::cable)
