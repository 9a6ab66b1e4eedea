add_library(cast_cable
  src/xpbd_rod.cpp
  src/chebyshev.cpp
  src/mlp.cpp
  src/mlp_training.cpp
  src/cable_simulation.cpp
  src/cable_dataset.cpp
  src/cable_model.cpp
  src/cable_training.cpp
  src/cable_envelope.cpp
  src/text_file.cpp)
add_library(cast::cable ALIAS cast_cable)
target_include_directories(cast_cable PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(cast_cable
  PUBLIC cast::robot cast::geometry
  PRIVATE cast_warnings)
