#pragma once
// Portable seeded randomness for the rover simulator: every draw comes from these hand-written generators and
// distributions (std:: distributions differ between standard libraries), so a seed gives the same recording
// on every machine. Hashes give position-keyed values (texture elements, per-frame noise) that do not depend
// on the order of evaluation, which keeps multi-threaded rendering deterministic.
#include <cmath>
#include <cstdint>

#include "cairn/core/splitmix64.hpp"

namespace cairn::sim {

// One SplitMix64 step from x (fsw/core's generator, as a pure function of its state).
[[nodiscard]] constexpr std::uint64_t splitmix64(std::uint64_t x) noexcept {
  return core::splitmix64_mix(x + core::kSplitMix64Gamma);
}

// A hash of several integers (cell coordinates, seed, layer).
[[nodiscard]] constexpr std::uint64_t hash_combine(std::uint64_t a, std::uint64_t b) noexcept {
  return splitmix64(a ^ (splitmix64(b) + 0x632BE59BD9B4E019ULL + (a << 6) + (a >> 2)));
}
// One finaliser over odd-constant multiples: cheap enough for per-pixel texture lookups.
[[nodiscard]] constexpr std::uint64_t hash3(std::uint64_t seed, std::int64_t i, std::int64_t j) noexcept {
  return splitmix64(seed ^ (static_cast<std::uint64_t>(i) * 0xD1B54A32D192ED03ULL) ^
                    (static_cast<std::uint64_t>(j) * 0xABC98388FB8FAC03ULL));
}

// Top 53 bits as a double in [0, 1).
[[nodiscard]] constexpr double unit_double(std::uint64_t bits) noexcept {
  return static_cast<double>(bits >> 11) * (1.0 / 9007199254740992.0);
}

// xoshiro256** (Blackman & Vigna 2018), seeded through splitmix64.
class Rng {
 public:
  explicit Rng(std::uint64_t seed) noexcept {
    std::uint64_t x = seed;
    for (std::uint64_t& w : s_) {
      x += 0x9E3779B97F4A7C15ULL;
      w = splitmix64(x);
    }
  }
  std::uint64_t next() noexcept {
    const std::uint64_t result = rotl(s_[1] * 5, 7) * 9;
    const std::uint64_t t = s_[1] << 17;
    s_[2] ^= s_[0];
    s_[3] ^= s_[1];
    s_[1] ^= s_[2];
    s_[0] ^= s_[3];
    s_[2] ^= t;
    s_[3] = rotl(s_[3], 45);
    return result;
  }
  double uniform() noexcept { return unit_double(next()); }
  double uniform(double lo, double hi) noexcept { return lo + (hi - lo) * uniform(); }
  // Box-Muller, one value per call (the second is discarded: simpler state, and speed does not matter here).
  double normal() noexcept {
    double u1 = uniform();
    if (u1 < 1e-300) u1 = 1e-300;
    const double u2 = uniform();
    return std::sqrt(-2.0 * std::log(u1)) * std::cos(6.283185307179586 * u2);
  }

 private:
  static constexpr std::uint64_t rotl(std::uint64_t x, int k) noexcept { return (x << k) | (x >> (64 - k)); }
  std::uint64_t s_[4]{};
};

}  // namespace cairn::sim
