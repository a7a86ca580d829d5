#pragma once
// The front end's per-pixel kernels behind one table of function pointers, one table per instruction set: the
// scalar reference (always built, the definition of every kernel's result), SSE2 and AVX2 on x86-64, NEON on
// aarch64. Every vectorised kernel gives the scalar kernel's result bit for bit (integer arithmetic only; tested
// on random and edge-case images), so the choice changes time, never output. The table is chosen once, at
// init: `SimdMode::kScalar` takes the scalar one, `kAuto` the widest this build has and this CPU runs (AVX2 after
// a CPUID check), `kSse2` the SSE2 table on x86-64 (16-byte lanes like the rover's NEON: the closer proxy for
// measuring the rover's front end on a host). Kernels touch no heap, throw nothing and run fixed-length loops.
#include <cstdint>
#include <span>

namespace cairn::vision {

enum class SimdMode : std::uint8_t { kAuto, kScalar, kSse2 };
enum class SimdIsa : std::uint8_t { kScalar, kSse2, kAvx2, kNeon };

[[nodiscard]] const char* simd_isa_name(SimdIsa isa) noexcept;

// First-order moments (m10, m01) of a disc: the intensity centroid direction (orb_descriptor.hpp).
struct CentroidMoments {
  std::int32_t m10 = 0;
  std::int32_t m01 = 0;
  friend bool operator==(const CentroidMoments&, const CentroidMoments&) = default;
};

namespace simd {

// Σ ix², Σ iy², Σ ix·iy of central differences over a 7x7 window (harris.hpp).
struct HarrisSums {
  std::int32_t sxx = 0;
  std::int32_t syy = 0;
  std::int32_t sxy = 0;
  friend bool operator==(const HarrisSums&, const HarrisSums&) = default;
};

// Σ g gᵀ (a, b, c) and Σ g gᵀ p (bx, by) over a 9x9 window, p relative to its centre (corner_refinement.hpp).
// Every sum is below 2³¹ in magnitude for 8-bit images (|g| ≤ 255, |p| ≤ 4, 81 pixels: |bx| ≤ 4.3e7).
struct RefineSums {
  std::int32_t a = 0;
  std::int32_t b = 0;
  std::int32_t c = 0;
  std::int32_t bx = 0;
  std::int32_t by = 0;
  friend bool operator==(const RefineSums&, const RefineSums&) = default;
};

struct Kernels {
  SimdIsa isa = SimdIsa::kScalar;

  // Pyramid (image_pyramid.hpp). [1 4 6 4 1] along one row of `width` pixels, borders replicated.
  void (*binomial_row)(const std::uint8_t* src, std::int32_t width, std::uint16_t* out) noexcept = nullptr;
  // (r0 + 4 r1 + 6 r2 + 4 r3 + r4 + 128) >> 8 down a column, for `width` columns.
  void (*binomial_column)(const std::uint16_t* const* rows5, std::int32_t width, std::uint8_t* out) noexcept = nullptr;
  // out[x] = src[2x] for x < out_width.
  void (*decimate_row)(const std::uint8_t* src, std::int32_t out_width, std::uint8_t* out) noexcept = nullptr;

  // FAST-9 (fast_detector.hpp) on row pixels x0 <= x < x1 (3 pixels of image around each): for every pixel whose
  // score is at least `threshold` (1..254), scores[x] = score and x is appended to xs, in increasing x. Returns
  // how many were appended (at most x1 - x0).
  std::int32_t (*fast_row)(const std::uint8_t* row, std::int32_t stride, std::int32_t x0, std::int32_t x1,
                           std::int32_t threshold, std::uint8_t* scores, std::int16_t* xs) noexcept = nullptr;

  // Window sums around `centre` (row pointer arithmetic with `stride`): Harris needs 4 pixels of image on every
  // side, the refinement 5, the centroid kPatchRadius (15).
  HarrisSums (*harris_sums)(const std::uint8_t* centre, std::int32_t stride) noexcept = nullptr;
  RefineSums (*refine_sums)(const std::uint8_t* centre, std::int32_t stride) noexcept = nullptr;
  CentroidMoments (*centroid)(const std::uint8_t* centre, std::int32_t stride) noexcept = nullptr;

  // The 256 steered-BRIEF tests of orientation bin `bin` (0..kOrientationBins-1) around `centre` of a smoothed
  // image, kPatchRadius pixels of image on every side (orb_descriptor.hpp).
  void (*describe)(const std::uint8_t* centre, std::int32_t stride, std::int32_t bin,
                   std::uint64_t* words4) noexcept = nullptr;

  // Hamming distances of the 256-bit descriptor `query4` (4 words) to `count` descriptors stored one after the
  // other (4 words each) into out[0..count) (matching.hpp).
  void (*hamming)(const std::uint64_t* query4, const std::uint64_t* train, std::int32_t count,
                  std::int32_t* out) noexcept = nullptr;
};

// The scalar reference: plain loops, the definition of every kernel.
[[nodiscard]] const Kernels& scalar_kernels() noexcept;

// kScalar: the reference. kAuto: the widest table this build has and this CPU supports. kSse2: the SSE2 table
// (x86-64 only; elsewhere the scalar reference, and the configuration refuses it: `has_table`).
[[nodiscard]] const Kernels& kernels(SimdMode mode) noexcept;

// Whether this build has the table `mode` names (kSse2: x86-64 builds only; the others always).
[[nodiscard]] bool has_table(SimdMode mode) noexcept;

// Every table this build has and this CPU supports, the scalar reference first (the tests compare each with it).
[[nodiscard]] std::span<const Kernels* const> available_kernels() noexcept;

}  // namespace simd
}  // namespace cairn::vision
