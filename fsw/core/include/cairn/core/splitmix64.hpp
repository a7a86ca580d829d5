#pragma once
// SplitMix64 (Steele, Lea & Flood, "Fast splittable pseudorandom number generators", OOPSLA 2014): the one small
// PRNG of cairn. The flight software needs fixed-seed randomness that is the same on every machine and standard
// library (RANSAC hypotheses, the BRIEF pattern, rigid-body quadruples, fault plans, the simulator's seeds), and
// std:: engines plus distributions do not promise that. Everything is constexpr, so a pattern can be fixed at
// compile time, and nothing allocates.
#include <cstdint>

namespace cairn::core {

inline constexpr std::uint64_t kSplitMix64Gamma = 0x9E3779B97F4A7C15ULL;

// The output function alone: a bijective 64-bit mixer, usable as a hash of an integer.
[[nodiscard]] constexpr std::uint64_t splitmix64_mix(std::uint64_t z) noexcept {
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
  return z ^ (z >> 31);
}

// The generator: a Weyl sequence through the mixer. `state` is public so that a caller can seed, copy or
// checkpoint it as a plain value.
struct SplitMix64 {
  std::uint64_t state = 0;

  constexpr std::uint64_t next() noexcept {
    state += kSplitMix64Gamma;
    return splitmix64_mix(state);
  }
  // Top 53 bits as a double in [0, 1).
  constexpr double uniform() noexcept { return static_cast<double>(next() >> 11) * 0x1.0p-53; }
  // In [0, n) for n > 0 by modulo (the bias, below n / 2^64, is irrelevant at the sizes used); 0 for n == 0.
  constexpr std::uint64_t below(std::uint64_t n) noexcept { return n == 0 ? 0 : next() % n; }
};

}  // namespace cairn::core
