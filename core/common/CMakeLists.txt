# Header-only vocabulary below every module that computes: what stops a long computation
# (Termination). No dependencies but the standard library.
add_library(cast_common INTERFACE)
add_library(cast::common ALIAS cast_common)
target_include_directories(cast_common INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/include)
