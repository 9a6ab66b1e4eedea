file(GLOB graph_test_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
cast_add_test(graph_tests SOURCES ${graph_test_sources} LIBS cast::graph cast::graph_internal)
