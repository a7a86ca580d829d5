#include "cairn/core/splitmix64.hpp"

#include <gtest/gtest.h>

#include <cstdint>

namespace {

using cairn::core::SplitMix64;

// Reference values of the published algorithm (Vigna's splitmix64.c, seed 1234567), computed independently of
// this header: a change of the generator would silently change every recording, fault plan and RANSAC run.
TEST(SplitMix64, MatchesThePublishedSequence) {
  SplitMix64 rng{1234567};
  EXPECT_EQ(rng.next(), 6457827717110365317ULL);
  EXPECT_EQ(rng.next(), 3203168211198807973ULL);
  EXPECT_EQ(rng.next(), 9817491932198370423ULL);
  EXPECT_EQ(rng.next(), 4593380528125082431ULL);
  EXPECT_EQ(rng.next(), 16408922859458223821ULL);
}

TEST(SplitMix64, IsUsableAtCompileTime) {
  constexpr std::uint64_t first = [] {
    SplitMix64 rng{1234567};
    return rng.next();
  }();
  static_assert(first == 6457827717110365317ULL);
  EXPECT_EQ(first, 6457827717110365317ULL);
}

TEST(SplitMix64, UniformIsInTheUnitIntervalAndBelowStaysBelow) {
  SplitMix64 rng{42};
  double sum = 0.0;
  constexpr int kDraws = 100000;
  for (int i = 0; i < kDraws; ++i) {
    const double u = rng.uniform();
    ASSERT_GE(u, 0.0);
    ASSERT_LT(u, 1.0);
    sum += u;
    ASSERT_LT(rng.below(7), 7U);
  }
  EXPECT_NEAR(sum / kDraws, 0.5, 0.005);  // 5.5 standard errors of the mean (σ = 0.289 / √1e5)
  EXPECT_EQ(rng.below(0), 0U);
}

}  // namespace
