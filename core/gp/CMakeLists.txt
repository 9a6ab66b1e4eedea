add_library(cast_gp src/gp_prior.cpp src/measurement_factor.cpp)
add_library(cast::gp ALIAS cast_gp)
target_include_directories(cast_gp PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(cast_gp PUBLIC cast::graph Eigen3::Eigen PRIVATE cast_warnings)
