file(GLOB costs_test_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
cast_add_test(costs_tests SOURCES ${costs_test_sources} LIBS cast::costs)
