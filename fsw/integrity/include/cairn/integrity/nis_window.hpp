#pragma once
// A sliding window of normalised innovation squared (NIS) over the last vision updates, and its chi-square test
// (Bar-Shalom, Li and Kirubarajan, "Estimation with Applications to Tracking and Navigation", §5.4: a consistent
// filter's summed NIS over N blocks of d rows is χ²(N·d)).
//
// The estimator reports, per update, the number of accepted blocks and the sum of their NIS/dof, and how many
// blocks its χ² gates refused. Accepted blocks enter the window with their NIS; a gated block's NIS is unknown
// but above its gate, so it is credited with the gate's value per dof (a lower bound: a diverged filter whose
// blocks are all refused still fails the test). Each block is counted as 2 dof (a point measurement); a
// rigid-body block (6 dof) then weighs 3 times too little variance, which makes the test conservative.
//
// Fixed memory (kMaxNisWindow entries), no heap, O(window) per push.
#include <array>
#include <cstdint>

namespace cairn::integrity {

inline constexpr int kMaxNisWindow = 128;

// The p-quantile of χ²(k) (Wilson and Hilferty 1931: k (1 − 2/9k + z_p √(2/9k))³, within 1 % for k ≥ 10).
[[nodiscard]] double chi2_quantile(double k, double p) noexcept;
// Φ⁻¹(p) of the standard normal, 0 < p < 1 (bisection on erfc: init time, or rarely).
[[nodiscard]] double normal_quantile(double p) noexcept;

struct NisWindowConfig {
  int window = 30;                   // update batches in the window (1..kMaxNisWindow)
  int min_blocks = 30;               // fewer blocks in the window: no verdict
  double confidence = 0.9999;        // the χ² bound's quantile
  // The bound is multiplied by this: the χ² test assumes an exactly consistent filter, and a linearised
  // EKF-SLAM runs somewhat above it (the integration tests' scrolled-texture scene reaches 1.7× the bound without
  // anything being wrong with the estimate), while a diverged one is an order of magnitude above.
  double tolerance = 2.5;
  double gated_nis_per_dof = 4.605;  // credited to a gated block (χ²(2) 99 % gate / 2)
  double dof_per_block = 2.0;
};

struct NisVerdict {
  bool decided = false;      // enough blocks for a verdict
  bool consistent = true;
  double statistic = 0.0;    // Σ NIS over the window (dof_per_block · Σ NIS/dof)
  double bound = 0.0;        // tolerance · χ²_confidence(dof)
  double dof = 0.0;
  std::uint32_t blocks = 0;
};

class NisWindow {
 public:
  // False for a window outside 1..kMaxNisWindow or a confidence outside (0, 1).
  [[nodiscard]] bool configure(const NisWindowConfig& config) noexcept;
  void clear() noexcept;
  // One update batch: `accepted` blocks whose NIS/dof sum to `nis_per_dof_sum`, and `gated` refused blocks.
  void push(std::uint32_t accepted, double nis_per_dof_sum, std::uint32_t gated) noexcept;
  [[nodiscard]] NisVerdict verdict() const noexcept;
  [[nodiscard]] int size() const noexcept { return count_; }

 private:
  struct Entry {
    std::uint32_t blocks = 0;
    double nis_sum = 0.0;  // Σ NIS/dof, gated blocks included at their credit
  };
  NisWindowConfig config_{};
  double z_ = 3.09;
  std::array<Entry, kMaxNisWindow> entries_{};
  int head_ = 0;
  int count_ = 0;
};

}  // namespace cairn::integrity
