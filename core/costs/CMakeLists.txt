add_library(cast_costs
  src/collision_model.cpp
  src/collision_costs.cpp
  src/cost_factors.cpp
  src/cable_cost.cpp)
add_library(cast::costs ALIAS cast_costs)
target_include_directories(cast_costs PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(cast_costs
  PUBLIC cast::robot cast::geometry cast::gp cast::graph cast::cable
  PRIVATE cast_warnings)
