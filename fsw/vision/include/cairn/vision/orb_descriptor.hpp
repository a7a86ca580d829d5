#pragma once
// Orientation by the intensity centroid and a 256-bit rotated BRIEF descriptor (Rublee et al. 2011, ORB).
// The 256 point-pair tests are drawn once, at compile time, from a seeded integer PRNG (an isotropic
// Gaussian-like spread of σ ≈ 31/5 px, Calonder et al. 2010, "G II"), and pre-rotated into kOrientationBins
// bins so that describing is a table walk.
#include <array>
#include <bit>
#include <cstdint>

#include "cairn/hal/camera.hpp"
#include "cairn/vision/simd.hpp"

namespace cairn::vision {

inline constexpr std::int32_t kPatchRadius = 15;  // 31x31 patch; features need kPatchRadius + 1 px of border
inline constexpr std::int32_t kOrientationBins = 32;
inline constexpr std::int32_t kDescriptorBits = 256;

struct Descriptor256 {
  std::array<std::uint64_t, 4> words{};
  friend bool operator==(const Descriptor256&, const Descriptor256&) = default;
};

[[nodiscard]] inline std::int32_t hamming(const Descriptor256& a, const Descriptor256& b) noexcept {
  return std::popcount(a.words[0] ^ b.words[0]) + std::popcount(a.words[1] ^ b.words[1]) +
         std::popcount(a.words[2] ^ b.words[2]) + std::popcount(a.words[3] ^ b.words[3]);
}

// First-order moments (m10, m01, simd.hpp) of the disc of radius kPatchRadius around (x, y): the intensity
// centroid direction (Rosin 1999; ORB Eq. 2-3). (x, y) must be kPatchRadius from the edges.
[[nodiscard]] CentroidMoments intensity_centroid(const hal::ImageView& image, std::int32_t x, std::int32_t y,
                                                 const simd::Kernels& kernels = simd::scalar_kernels()) noexcept;

// Its angle (rad, atan2 convention in image axes: x right, y down).
[[nodiscard]] float intensity_centroid_angle(const hal::ImageView& image, std::int32_t x, std::int32_t y) noexcept;

// The orientation bin of an angle: round(angle / (2π / kOrientationBins)) mod kOrientationBins.
[[nodiscard]] std::int32_t orientation_bin(float angle) noexcept;

// The same bin straight from the moments, as the bin whose centre direction has the largest dot product with
// (m10, m01). No libm call, so the descriptor is bit-identical on every target.
[[nodiscard]] std::int32_t orientation_bin(const CentroidMoments& m) noexcept;

// The descriptor at (x, y) of a smoothed image with the test pattern rotated into `bin`. (x, y) must be
// kPatchRadius from the edges.
void describe(const hal::ImageView& smoothed, std::int32_t x, std::int32_t y, std::int32_t bin, Descriptor256& out,
              const simd::Kernels& kernels = simd::scalar_kernels()) noexcept;

}  // namespace cairn::vision
