// Session ids: 128 bits from the CSPRNG, well-formed, no collisions, and no
// visible structure (each hex digit position is close to uniform).
#include <gtest/gtest.h>

#include <array>
#include <cctype>
#include <string>

#include "absl/container/flat_hash_set.h"
#include "server/session_manager.h"

namespace floc::server {
namespace {

TEST(SessionIdTest, WellFormedUniqueAndUniform) {
  constexpr int kIds = 100000;
  absl::flat_hash_set<std::string> seen;
  seen.reserve(kIds);
  // counts[position][digit]
  std::array<std::array<int, 16>, 32> counts{};
  for (int i = 0; i < kIds; ++i) {
    const std::string id = RandomSessionId();
    ASSERT_EQ(id.size(), 34u) << id;
    ASSERT_EQ(id.substr(0, 2), "s-");
    for (int p = 0; p < 32; ++p) {
      const char c = id[2 + p];
      ASSERT_TRUE(std::isxdigit(static_cast<unsigned char>(c)) && !std::isupper(c)) << id;
      ++counts[p][c <= '9' ? c - '0' : c - 'a' + 10];
    }
    ASSERT_TRUE(seen.insert(id).second) << "collision after " << i << " ids: " << id;
  }
  // Each position's digits: expected 6250 each, std ~77; 6 sigma bounds. A
  // counter-based or low-entropy generator (e.g. fixed high bits) fails here.
  for (int p = 0; p < 32; ++p) {
    for (int d = 0; d < 16; ++d) {
      EXPECT_NEAR(counts[p][d], kIds / 16, 470) << "position " << p << " digit " << d;
    }
  }
}

}  // namespace
}  // namespace floc::server
