# One library target per module; dependencies point one way (see docs/ and ARCHITECTURE.md).
add_subdirectory(common)
add_subdirectory(geometry)
add_subdirectory(graph)
add_subdirectory(gp)
add_subdirectory(robot)
add_subdirectory(cable)
add_subdirectory(costs)
add_subdirectory(planning)
