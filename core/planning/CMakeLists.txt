find_package(ompl 1.5 REQUIRED)

# The optimizer's cost terms: one builder file each (docs/optimizer.md, "Adding a cost term").
file(GLOB cost_term_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/cost_terms/*.cpp)

add_library(cast_planning src/gpmp.cpp src/cost_terms.cpp ${cost_term_sources}
  src/inverse_kinematics.cpp src/time_parameterization.cpp
  src/certification.cpp src/sphere_checker.cpp src/ompl_subspace.cpp src/rrt_seed.cpp src/baseline.cpp src/pipeline.cpp src/plan_stages.cpp
  src/workspace.cpp src/assembly.cpp src/trajectory_estimator.cpp src/replanning.cpp src/execution.cpp
  src/simulated_cell.cpp src/robot_geometry.cpp)
add_library(cast::planning ALIAS cast_planning)
target_include_directories(cast_planning PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(cast_planning
  PUBLIC cast::costs cast::graph cast::geometry cast::cable
  PRIVATE cast::gp cast::common cast_warnings ${OMPL_LIBRARIES})
# OMPL is private and its headers are treated as system headers (warnings are not ours).
target_include_directories(cast_planning SYSTEM PRIVATE ${OMPL_INCLUDE_DIR})
