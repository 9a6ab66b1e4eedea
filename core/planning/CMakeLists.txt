add_library(cast_planning src/gpmp.cpp src/inverse_kinematics.cpp src/time_parameterization.cpp
  src/certification.cpp)
add_library(cast::planning ALIAS cast_planning)
target_include_directories(cast_planning PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(cast_planning
  PUBLIC cast::costs cast::graph cast::geometry
  PRIVATE cast::gp cast_warnings)
