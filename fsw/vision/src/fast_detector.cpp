#include "cairn/vision/fast_detector.hpp"

#include <algorithm>
#include <array>
#include <cstring>
#include <new>

namespace cairn::vision {
namespace {

// Portable 16-lane byte vectors (GCC/Clang vector extensions): SSE2 on x86-64, NEON on aarch64, no intrinsics.
using U8x16 = std::uint8_t __attribute__((vector_size(16)));
using Mask16 = std::int8_t __attribute__((vector_size(16)));

inline U8x16 load16(const std::uint8_t* p) noexcept {
  U8x16 v;
  std::memcpy(&v, p, sizeof(v));
  return v;
}

inline bool any_lane(Mask16 m) noexcept {
  std::uint64_t halves[2];
  std::memcpy(halves, &m, sizeof(halves));
  return (halves[0] | halves[1]) != 0;
}

// The 16 pixels of the Bresenham circle of radius 3, clockwise from the top (Rosten & Drummond 2006, Fig. 1).
constexpr std::array<std::int8_t, 16> kCircleX = {0, 1, 2, 3, 3, 3, 2, 1, 0, -1, -2, -3, -3, -3, -2, -1};
constexpr std::array<std::int8_t, 16> kCircleY = {-3, -3, -2, -1, 0, 1, 2, 3, 3, 3, 2, 1, 0, -1, -2, -3};

std::array<std::ptrdiff_t, 16> circle_offsets(std::int32_t stride) noexcept {
  std::array<std::ptrdiff_t, 16> o{};
  for (std::size_t k = 0; k < 16; ++k) o[k] = static_cast<std::ptrdiff_t>(kCircleY[k]) * stride + kCircleX[k];
  return o;
}

// A 9-arc covers two neighbouring compass pixels (0/4/8/12) of one sign: 16 pixels at once reject most
// of the image before any per-pixel work (the test OpenCV's SIMD FAST also starts with). The lanes set are the
// centres p[0..15] that may be corners.
inline Mask16 compass_candidates(const std::uint8_t* p, const std::array<std::ptrdiff_t, 16>& o,
                                 std::int32_t threshold) noexcept {
  const auto tv = static_cast<std::uint8_t>(threshold);
  const U8x16 c = load16(p);
  const U8x16 hi = c + tv;
  const U8x16 lo = c - tv;
  const Mask16 hi_ok = c <= static_cast<std::uint8_t>(255 - threshold);  // c + t did not wrap
  const Mask16 lo_ok = c >= tv;                                            // c - t did not wrap
  const U8x16 p0 = load16(p + o[0]);
  const U8x16 p4 = load16(p + o[4]);
  const U8x16 p8 = load16(p + o[8]);
  const U8x16 p12 = load16(p + o[12]);
  const Mask16 b0 = p0 > hi;
  const Mask16 b4 = p4 > hi;
  const Mask16 b8 = p8 > hi;
  const Mask16 b12 = p12 > hi;
  const Mask16 d0 = p0 < lo;
  const Mask16 d4 = p4 < lo;
  const Mask16 d8 = p8 < lo;
  const Mask16 d12 = p12 < lo;
  const Mask16 bright = ((b0 & b4) | (b4 & b8) | (b8 & b12) | (b12 & b0)) & hi_ok;
  const Mask16 dark = ((d0 & d4) | (d4 & d8) | (d8 & d12) | (d12 & d0)) & lo_ok;
  return bright | dark;
}

// A run of 9 set bits in a 16-bit circle mask, the run allowed to wrap around the circle.
inline bool has_run9(std::uint32_t m) noexcept {
  m |= m << 16;
  std::uint32_t r = m & (m >> 1);  // runs of 2
  r &= r >> 2;                     // 4
  r &= r >> 4;                     // 8
  r &= m >> 8;                     // 9
  return r != 0;
}

// The exact arc test, then the score for the few that pass; returns 0 for a non-corner. Antipodal pairs
// first (any 9-arc holds one pixel of every antipodal pair, so each pair must agree with the arc's sign),
// then runs of 9 set bits in the 16-bit sign masks (doubled to 32 bits for the wrap-around). `tab` classifies
// circle - centre + 255 (1 darker, 2 brighter than the threshold).
inline std::uint8_t full_arc_test(const std::uint8_t* p, const std::array<std::uint8_t, 511>& tab,
                                  const std::array<std::ptrdiff_t, 16>& o, std::int32_t stride) noexcept {
  const std::uint8_t* t = tab.data() + 255 - p[0];
  std::array<std::uint32_t, 16> v{};
  for (std::size_t k = 0; k < 16; ++k) v[k] = t[p[o[k]]];
  std::uint32_t d = (v[0] | v[8]) & (v[4] | v[12]) & (v[2] | v[10]) & (v[6] | v[14]);
  if (d == 0) return 0;
  d &= (v[1] | v[9]) & (v[3] | v[11]) & (v[5] | v[13]) & (v[7] | v[15]);
  if (d == 0) return 0;
  std::uint32_t dark = 0;
  std::uint32_t bright = 0;
  for (std::uint32_t k = 0; k < 16; ++k) {
    dark |= (v[k] & 1U) << k;
    bright |= (v[k] >> 1) << k;
  }
  if (!has_run9(dark) && !has_run9(bright)) return 0;
  return fast9_score(p, stride);
}

}  // namespace

std::uint8_t fast9_score(const std::uint8_t* p, std::int32_t stride) noexcept {
  const auto o = circle_offsets(stride);
  const int c = p[0];
  std::array<int, 25> d{};  // centre minus circle, wrapped so every 9-arc is contiguous
  for (std::size_t k = 0; k < 16; ++k) d[k] = c - p[o[k]];
  for (std::size_t k = 16; k < 25; ++k) d[k] = d[k - 16];
  // Sliding min/max over 9 by doubling windows: the arc's weakest pixel decides its threshold.
  std::array<int, 24> mn2{};
  std::array<int, 24> mx2{};
  for (std::size_t k = 0; k < 24; ++k) {
    mn2[k] = std::min(d[k], d[k + 1]);
    mx2[k] = std::max(d[k], d[k + 1]);
  }
  int dark = 0;    // max over arcs of min(c - p): every pixel darker by more than t
  int bright = 0;  // max over arcs of min(p - c)
  for (std::size_t k = 0; k < 16; ++k) {
    const int mn4a = std::min(mn2[k], mn2[k + 2]);
    const int mn4b = std::min(mn2[k + 4], mn2[k + 6]);
    const int mx4a = std::max(mx2[k], mx2[k + 2]);
    const int mx4b = std::max(mx2[k + 4], mx2[k + 6]);
    dark = std::max(dark, std::min(std::min(mn4a, mn4b), d[k + 8]));
    bright = std::max(bright, -std::max(std::max(mx4a, mx4b), d[k + 8]));
  }
  // The arc test is strict (> t), so the largest passing threshold is one less than the weakest difference.
  return static_cast<std::uint8_t>(std::clamp(std::max(dark, bright) - 1, 0, 255));
}

Status FastDetector::init(std::int32_t max_width) noexcept {
  if (max_width <= 0 || max_width > 32767) return Status::kConfig;
  const auto n = static_cast<std::size_t>(3) * static_cast<std::size_t>(max_width);
  scores_.reset(new (std::nothrow) std::uint8_t[n]());
  positions_.reset(new (std::nothrow) std::int16_t[n]());
  if (!scores_ || !positions_) return Status::kConfig;
  max_width_ = max_width;
  return Status::kOk;
}

std::int32_t FastDetector::detect(const hal::ImageView& image, std::int32_t threshold, std::int32_t border,
                                  std::span<Corner> out, std::uint64_t& overflow) noexcept {
  if (image.empty() || image.width > max_width_ || border < 3 || threshold < 1 || threshold > 254) return 0;
  const std::int32_t w = image.width;
  const std::int32_t h = image.height;
  const std::int32_t x0 = border;
  const std::int32_t x1 = w - border;  // exclusive
  const std::int32_t y0 = border;
  const std::int32_t y1 = h - border;
  if (x1 <= x0 || y1 <= y0) return 0;

  // 1 = darker than centre - t, 2 = brighter than centre + t, indexed by (circle - centre + 255).
  std::array<std::uint8_t, 511> tab{};
  for (int i = 0; i < 511; ++i) {
    const int diff = i - 255;
    tab[static_cast<std::size_t>(i)] = static_cast<std::uint8_t>(diff < -threshold ? 1 : (diff > threshold ? 2 : 0));
  }
  const auto o = circle_offsets(image.stride);
  const auto row_scores = [&](std::int32_t slot) { return scores_.get() + static_cast<std::ptrdiff_t>(slot) * w; };
  const auto row_positions = [&](std::int32_t slot) {
    return positions_.get() + static_cast<std::ptrdiff_t>(slot) * max_width_;
  };
  std::array<std::int32_t, 3> counts{};
  std::memset(scores_.get(), 0, static_cast<std::size_t>(3) * static_cast<std::size_t>(w));

  std::int32_t written = 0;
  // Keeps the corners of row y - 1 that are 3x3 maxima. Ties break by raster order (strict against earlier
  // neighbours, non-strict against later ones) so a plateau yields exactly one corner.
  auto suppress_row = [&](std::int32_t y) {
    const std::int32_t slot = y % 3;
    const std::uint8_t* above = row_scores((y + 2) % 3);
    const std::uint8_t* here = row_scores(slot);
    const std::uint8_t* below = row_scores((y + 1) % 3);
    const std::int16_t* xs = row_positions(slot);
    for (std::int32_t i = 0; i < counts[static_cast<std::size_t>(slot)]; ++i) {
      const std::int32_t x = xs[i];
      const std::uint8_t s = here[x];
      const bool is_max = s > above[x - 1] && s > above[x] && s > above[x + 1] && s > here[x - 1] &&
                          s >= here[x + 1] && s >= below[x - 1] && s >= below[x] && s >= below[x + 1];
      if (!is_max) continue;
      if (written < static_cast<std::int32_t>(out.size())) {
        out[static_cast<std::size_t>(written++)] = Corner{static_cast<std::int16_t>(x), static_cast<std::int16_t>(y), s};
      } else {
        ++overflow;
      }
    }
  };
  auto clear_row = [&](std::int32_t slot) {
    std::uint8_t* s = row_scores(slot);
    const std::int16_t* xs = row_positions(slot);
    for (std::int32_t i = 0; i < counts[static_cast<std::size_t>(slot)]; ++i) s[xs[i]] = 0;
    counts[static_cast<std::size_t>(slot)] = 0;
  };

  for (std::int32_t y = y0; y < y1; ++y) {
    const std::int32_t slot = y % 3;
    clear_row(slot);  // it held row y - 3, already suppressed
    std::uint8_t* scores = row_scores(slot);
    std::int16_t* xs = row_positions(slot);
    std::int32_t n = 0;
    const std::uint8_t* row = image.data + static_cast<std::ptrdiff_t>(y) * image.stride;
    for (std::int32_t xb = x0; xb + 16 <= x1; xb += 16) {
      const std::uint8_t* p = row + xb;
      const Mask16 maybe = compass_candidates(p, o, threshold);
      if (!any_lane(maybe)) continue;
      for (std::int32_t j = 0; j < 16; ++j) {
        if (maybe[j] == 0) continue;
        const std::uint8_t score = full_arc_test(p + j, tab, o, image.stride);
        if (score < threshold) continue;
        scores[xb + j] = score;
        xs[n++] = static_cast<std::int16_t>(xb + j);
      }
    }
    for (std::int32_t x = x0 + ((x1 - x0) / 16) * 16; x < x1; ++x) {
      const std::uint8_t score = full_arc_test(row + x, tab, o, image.stride);
      if (score < threshold) continue;
      scores[x] = score;
      xs[n++] = static_cast<std::int16_t>(x);
    }
    counts[static_cast<std::size_t>(slot)] = n;
    if (y > y0) suppress_row(y - 1);
  }
  // The last row's lower neighbours are outside the detection window: clear that slot and suppress.
  clear_row(y1 % 3);
  suppress_row(y1 - 1);
  return written;
}

}  // namespace cairn::vision
