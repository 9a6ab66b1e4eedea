# Vocabulary below every module that computes: what stops a long computation (Termination,
# header-only) and the content hash (SHA-256, OpenSSL's libcrypto).
find_package(OpenSSL REQUIRED)
add_library(cast_common STATIC src/content_hash.cpp)
add_library(cast::common ALIAS cast_common)
target_include_directories(cast_common PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(cast_common PRIVATE OpenSSL::Crypto)
