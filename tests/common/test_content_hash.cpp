// The content hash against the standard's test vectors (FIPS 180-2).

#include "cast/common/content_hash.hpp"

#include <gtest/gtest.h>

#include <string>

namespace cast::common {
namespace {

TEST(ContentHash, Sha256MatchesTheStandardVectors) {
  EXPECT_EQ(sha256Hex("abc"), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
  EXPECT_EQ(sha256Hex(""), "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
  EXPECT_EQ(sha256Hex(std::string(1'000'000, 'a')),
            "cdc76e5c9914fb9281a1c7e284d73e67f1809a48a497200e046d39ccc7112cd0");
}

}  // namespace
}  // namespace cast::common
