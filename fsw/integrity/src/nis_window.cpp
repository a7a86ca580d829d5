#include "cairn/integrity/nis_window.hpp"

#include <algorithm>
#include <cmath>

namespace cairn::integrity {

double normal_quantile(double p) noexcept {
  if (!(p > 0.0 && p < 1.0)) return 0.0;
  double lo = -40.0;
  double hi = 40.0;
  for (int i = 0; i < 200; ++i) {  // Φ(z) = erfc(−z/√2)/2 is increasing; 200 halvings reach double precision
    const double mid = 0.5 * (lo + hi);
    if (0.5 * std::erfc(-mid / std::sqrt(2.0)) < p) {
      lo = mid;
    } else {
      hi = mid;
    }
  }
  return 0.5 * (lo + hi);
}

namespace {
double wilson_hilferty(double k, double z) noexcept {
  if (!(k > 0.0)) return 0.0;
  const double a = 2.0 / (9.0 * k);
  const double c = 1.0 - a + z * std::sqrt(a);
  return k * c * c * c;
}
}  // namespace

double chi2_quantile(double k, double p) noexcept { return wilson_hilferty(k, normal_quantile(p)); }

bool NisWindow::configure(const NisWindowConfig& config) noexcept {
  if (config.window < 1 || config.window > kMaxNisWindow || !(config.confidence > 0.0 && config.confidence < 1.0) ||
      config.min_blocks < 1 || !(config.gated_nis_per_dof >= 0.0) || !(config.dof_per_block > 0.0) ||
      !(config.tolerance >= 1.0)) {
    return false;
  }
  config_ = config;
  z_ = normal_quantile(config.confidence);
  clear();
  return true;
}

void NisWindow::clear() noexcept {
  head_ = 0;
  count_ = 0;
}

void NisWindow::push(std::uint32_t accepted, double nis_per_dof_sum, std::uint32_t gated) noexcept {
  if (accepted + gated == 0) return;
  // A non-finite or negative sum cannot come from a sane estimator: count it as the gated credit.
  const double sum = std::isfinite(nis_per_dof_sum) && nis_per_dof_sum >= 0.0
                         ? nis_per_dof_sum
                         : config_.gated_nis_per_dof * static_cast<double>(accepted);
  Entry& e = entries_[static_cast<std::size_t>(head_)];
  e.blocks = accepted + gated;
  e.nis_sum = sum + config_.gated_nis_per_dof * static_cast<double>(gated);
  head_ = (head_ + 1) % config_.window;
  count_ = std::min(count_ + 1, config_.window);
}

NisVerdict NisWindow::verdict() const noexcept {
  NisVerdict v;
  double sum = 0.0;
  std::uint64_t blocks = 0;
  for (int i = 0; i < count_; ++i) {
    blocks += entries_[static_cast<std::size_t>(i)].blocks;
    sum += entries_[static_cast<std::size_t>(i)].nis_sum;
  }
  v.blocks = static_cast<std::uint32_t>(std::min<std::uint64_t>(blocks, 0xffffffffU));
  v.dof = config_.dof_per_block * static_cast<double>(blocks);
  v.statistic = config_.dof_per_block * sum;
  v.decided = blocks >= static_cast<std::uint64_t>(config_.min_blocks);
  if (!v.decided) return v;
  v.bound = config_.tolerance * wilson_hilferty(v.dof, z_);
  v.consistent = v.statistic <= v.bound;
  return v;
}

}  // namespace cairn::integrity
