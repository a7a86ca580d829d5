#pragma once
// The probability p_d(r) that the sensor detects a landmark at range r, for the visibility counter and the
// negative information of the particle filters (fastslam2.hpp step 4) in place of a hard perceptual range: a
// landmark that is not seen counts as missed by p_d(r), so a far landmark that is rarely detected anyway is not
// deleted for being missed there.
//
// It comes from a recording's own detections (calibration, like the range noise): with landmarks spread
// uniformly over the plane, the number of detections between r and r + Δr is proportional to p_d(r) · r Δr, so
// p_d(r) ∝ h(r) / r for the histogram h of detection ranges, scaled to a maximum of 1.
#include <array>
#include <span>

namespace cairn::particle {

inline constexpr int kDetectionProfileBins = 32;

struct DetectionProfile {
  int bins = 0;        // 0: no profile (the perceptual range is the window of FastSlamConfig)
  double bin_m = 1.0;  // bin k holds ranges in [k · bin_m, (k + 1) · bin_m)
  std::array<double, kDetectionProfileBins> p{};
};

// From detection counts per bin (at most kDetectionProfileBins, bins of bin_m from 0). False, and no profile,
// without detections or with bin_m ≤ 0.
[[nodiscard]] inline bool detection_profile_from_counts(std::span<const double> counts, double bin_m,
                                                        DetectionProfile& out) noexcept {
  out = DetectionProfile{};
  if (!(bin_m > 0.0) || counts.empty()) return false;
  const int n = counts.size() < static_cast<std::size_t>(kDetectionProfileBins) ? static_cast<int>(counts.size())
                                                                                 : kDetectionProfileBins;
  double peak = 0.0;
  for (int k = 0; k < n; ++k) {
    const double centre = (k + 0.5) * bin_m;
    out.p[static_cast<std::size_t>(k)] = counts[static_cast<std::size_t>(k)] > 0.0 ? counts[static_cast<std::size_t>(k)] / centre : 0.0;
    if (out.p[static_cast<std::size_t>(k)] > peak) peak = out.p[static_cast<std::size_t>(k)];
  }
  if (!(peak > 0.0)) {
    out = DetectionProfile{};
    return false;
  }
  for (int k = 0; k < n; ++k) out.p[static_cast<std::size_t>(k)] /= peak;
  out.bins = n;
  out.bin_m = bin_m;
  return true;
}

// p_d at a range: its bin's value, 0 beyond the last bin.
[[nodiscard]] inline double detection_probability(const DetectionProfile& d, double range) noexcept {
  if (d.bins <= 0 || !(range >= 0.0)) return 0.0;
  const double k = range / d.bin_m;
  if (!(k < static_cast<double>(d.bins))) return 0.0;
  return d.p[static_cast<std::size_t>(k)];
}

}  // namespace cairn::particle
