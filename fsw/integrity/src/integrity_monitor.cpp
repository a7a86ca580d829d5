#include "cairn/integrity/integrity_monitor.hpp"

#include <algorithm>
#include <cmath>

#include <Eigen/Eigenvalues>

namespace cairn::integrity {
namespace {

using estimation::RoverMatrix;
using estimation::RoverVector;
namespace robot = estimation::robot;
constexpr int kDim = estimation::kRoverDim;

bool positive_finite(double v) noexcept { return std::isfinite(v) && v > 0.0; }

}  // namespace

bool IntegrityMonitor::configure(const IntegrityConfig& config, const estimation::RoverNoise& noise) noexcept {
  NisWindow w;
  const bool bad = !w.configure(config.nis) || !positive_finite(config.max_position_m) ||
                   !positive_finite(config.max_speed_mps) || !positive_finite(config.quaternion_norm_tolerance) ||
                   !positive_finite(config.max_position_sigma_m) || !(config.psd_tolerance >= 0.0) ||
                   !positive_finite(config.psd_check_period_s) || !positive_finite(config.snapshot_period_s) ||
                   !(config.reset_inflation >= 1.0) || !(config.reset_min_position_sigma_m >= 0.0) ||
                   !(config.reset_min_attitude_sigma_rad >= 0.0) || !(config.min_reset_interval_s >= 0.0) ||
                   !(config.dead_reckoning_s >= 0.0);
  if (bad) return false;
  config_ = config;
  noise_ = noise;
  window_ = w;
  counters_ = {};
  status_ = {};
  started_ = false;
  return true;
}

void IntegrityMonitor::start(const estimation::Estimator& estimator, Timestamp t) noexcept {
  window_.clear();
  pending_ = {};
  good_ = {};
  status_ = {};
  last_snapshot_ = Timestamp::invalid();
  last_full_check_ = t;
  last_reset_ = Timestamp::invalid();
  const estimation::EstimatorHealth& h = estimator.health();
  nis_count_seen_ = h.nis_count;
  nis_sum_seen_ = h.nis_mean * static_cast<double>(h.nis_count);
  gated_seen_ = h.gated;
  faults_seen_ = h.faults;
  repairs_seen_ = h.covariance_repairs;
  // The checks, snapshots and shadow dead reckoning are those of the rover's 16-state robot block; another robot
  // model (RoverSlam's constant-velocity camera mode) is not monitored.
  started_ = estimator.config().robot_dim == kDim;
}

void IntegrityMonitor::propagate(Shadow& s, Timestamp end, const estimation::RoverInput& u) noexcept {
  if (!s.valid || !end.valid() || !(end > s.time)) return;
  const double dt = (end - s.time).seconds_f();
  s.time = end;
  estimation::rover_predict(s.x, u, dt, noise_, step_);
  if (!step_.x_next.allFinite() || !step_.F.allFinite()) {
    s.valid = false;  // an input the filter would refuse too: this shadow is no longer a pose to fall back to
    return;
  }
  s.x = step_.x_next;
  s.p = step_.F * s.p * step_.F.transpose() + step_.G * step_.noise_variance.asDiagonal() * step_.G.transpose();
}

void IntegrityMonitor::observe_input(Timestamp end, const estimation::RoverInput& u) noexcept {
  if (!config_.enabled) return;
  propagate(pending_, end, u);
  propagate(good_, end, u);
}

Divergence IntegrityMonitor::check_robot(const estimation::Estimator& estimator) const noexcept {
  const estimation::EkfState& state = estimator.state();
  if (state.dim() < kDim) return Divergence::kNotFinite;
  const RoverVector x = Eigen::Map<const RoverVector>(state.mean_data());
  if (!x.allFinite()) return Divergence::kNotFinite;
  const RoverMatrix p = state.cov_block<kDim, kDim>(0, 0);
  if (!p.allFinite()) return Divergence::kNotFinite;
  for (int i = 0; i < kDim; ++i) {
    if (!(p(i, i) > 0.0)) return Divergence::kNotFinite;
  }
  if (std::abs(x.segment<4>(robot::kQuaternion).norm() - 1.0) > config_.quaternion_norm_tolerance) {
    return Divergence::kQuaternionNorm;
  }
  if (x.segment<3>(robot::kPosition).norm() > config_.max_position_m) return Divergence::kPositionBound;
  if (std::sqrt(p.block<3, 3>(robot::kPosition, robot::kPosition).trace()) > config_.max_position_sigma_m) {
    return Divergence::kPositionBound;
  }
  if (x.segment<3>(robot::kVelocity).norm() > config_.max_speed_mps) return Divergence::kSpeedBound;
  // The storage is symmetric by construction (lower triangle mirrored); the eigenvalues of a 16×16 on the stack.
  const Eigen::SelfAdjointEigenSolver<RoverMatrix> eig(p, Eigen::EigenvaluesOnly);
  if (eig.info() != Eigen::Success) return Divergence::kCovarianceNotPsd;
  const double largest = eig.eigenvalues().maxCoeff();
  if (eig.eigenvalues().minCoeff() < -config_.psd_tolerance * std::max(1.0, largest)) {
    return Divergence::kCovarianceNotPsd;
  }
  return Divergence::kNone;
}

Divergence IntegrityMonitor::check_full(const estimation::Estimator& estimator) noexcept {
  const estimation::EkfState& state = estimator.state();
  const int n = state.dim();
  for (int i = 0; i < n; ++i) {
    if (!std::isfinite(state.mean_data()[i])) return Divergence::kNotFinite;
  }
  for (int j = 0; j < n; ++j) {
    const double pjj = state.cov(j, j);
    if (!positive_finite(pjj)) return Divergence::kNotFinite;
    for (int i = j + 1; i < n; ++i) {
      const double pij = state.cov(i, j);
      if (!std::isfinite(pij)) return Divergence::kNotFinite;
      // The 2×2 minor [P_ii P_ij; P_ij P_jj] ≥ 0, with a relative slack for rounding.
      if (pij * pij > state.cov(i, i) * pjj * (1.0 + 1e-9)) return Divergence::kCovarianceNotPsd;
    }
  }
  return Divergence::kNone;
}

void IntegrityMonitor::take_snapshot(const estimation::Estimator& estimator, Timestamp now) noexcept {
  // The pending snapshot survived a whole period of passing checks: it becomes the good one.
  if (pending_.valid) {
    good_ = pending_;
    ++counters_.snapshots;
  }
  const estimation::EkfState& state = estimator.state();
  pending_.valid = true;
  pending_.time = now;
  pending_.x = Eigen::Map<const RoverVector>(state.mean_data());
  pending_.p = state.cov_block<kDim, kDim>(0, 0);
  last_snapshot_ = now;
}

Divergence IntegrityMonitor::check(const estimation::Estimator& estimator, Timestamp now) noexcept {
  if (!config_.enabled || !started_) return Divergence::kNone;
  ++counters_.checks;
  const estimation::EstimatorHealth& h = estimator.health();
  // The NIS of the updates since the last check (the estimator keeps a running mean: two sums give the period's).
  const double nis_sum = h.nis_mean * static_cast<double>(h.nis_count);
  const auto accepted = static_cast<std::uint32_t>(h.nis_count - nis_count_seen_);
  const auto gated = static_cast<std::uint32_t>(h.gated - gated_seen_);
  window_.push(accepted, nis_sum - nis_sum_seen_, gated);
  nis_count_seen_ = h.nis_count;
  nis_sum_seen_ = nis_sum;
  gated_seen_ = h.gated;

  Divergence d = Divergence::kNone;
  if (h.faults > faults_seen_) d = Divergence::kEstimatorFault;
  faults_seen_ = h.faults;
  // The estimator found its covariance not positive semi-definite and repaired it (covariance_audit.hpp): the
  // repair only added uncertainty, but a filter that got there is not to be trusted, so the policy decides.
  if (d == Divergence::kNone && h.covariance_repairs > repairs_seen_) d = Divergence::kCovarianceNotPsd;
  repairs_seen_ = h.covariance_repairs;
  if (d == Divergence::kNone) d = check_robot(estimator);
  if (d == Divergence::kNone && (!last_full_check_.valid() ||
                                 (now - last_full_check_).seconds_f() >= config_.psd_check_period_s)) {
    ++counters_.full_checks;
    last_full_check_ = now;
    d = check_full(estimator);
  }
  status_.nis = window_.verdict();
  if (d == Divergence::kNone && status_.nis.decided && !status_.nis.consistent) d = Divergence::kNisWindow;

  if (d != Divergence::kNone) {
    // One count per episode: a report-only monitor sees the same divergence at every check.
    if (!status_.diverged) {
      ++counters_.divergences;
      ++counters_.by_reason[static_cast<std::size_t>(d)];
    }
    status_.diverged = true;
    status_.last_reason = d;
    pending_.valid = false;  // this period did not pass: its start is no pose to promote
    return d;
  }
  status_.diverged = false;
  if (!last_snapshot_.valid() || (now - last_snapshot_).seconds_f() >= config_.snapshot_period_s) {
    take_snapshot(estimator, now);
  }
  return Divergence::kNone;
}

bool IntegrityMonitor::reset_due(Divergence d, Timestamp now) const noexcept {
  if (d == Divergence::kNone || config_.policy == ResetPolicy::kReportOnly) return false;
  // The estimator's own fault already threw the state away: waiting would only keep the start pose.
  if (d == Divergence::kEstimatorFault) return true;
  return !last_reset_.valid() || (now - last_reset_).seconds_f() >= config_.min_reset_interval_s;
}

ResetPlan IntegrityMonitor::plan_reset(const estimation::Estimator& estimator, Divergence reason) const noexcept {
  // Where to restart from: the good snapshot propagated by the odometry; without one (a divergence in the first
  // snapshot periods), the robot block as it is if that is a usable state (a NIS divergence: the map is what went
  // wrong); else the estimator's configured safe state. The map goes in every case: its landmarks are expressed
  // relative to a diverged pose.
  ResetPlan plan;
  if (good_.valid) {
    plan.from_state = true;
    plan.x = good_.x;
    plan.p = good_.p;
  } else if (reason == Divergence::kNisWindow && check_robot(estimator) == Divergence::kNone) {
    plan.from_state = true;
    plan.x = Eigen::Map<const RoverVector>(estimator.state().mean_data());
    plan.p = estimator.state().cov_block<kDim, kDim>(0, 0);
  }
  if (!plan.from_state) return plan;
  plan.p *= config_.reset_inflation;
  const double qn = plan.x.segment<4>(robot::kQuaternion).norm();
  if (qn > 0.0) plan.x.segment<4>(robot::kQuaternion) /= qn;
  plan.p = 0.5 * (plan.p + plan.p.transpose()).eval();
  const double sp = config_.reset_min_position_sigma_m;
  const double sq = 0.5 * config_.reset_min_attitude_sigma_rad;  // quaternion components: half the angle
  for (int i = 0; i < 3; ++i) {
    const int k = robot::kPosition + i;
    plan.p(k, k) = std::max(plan.p(k, k), sp * sp);
  }
  for (int i = 0; i < 4; ++i) {
    const int k = robot::kQuaternion + i;
    plan.p(k, k) = std::max(plan.p(k, k), sq * sq);
  }
  return plan;
}

void IntegrityMonitor::reset_applied(const estimation::Estimator& estimator, Timestamp now) noexcept {
  ++counters_.resets;
  last_reset_ = now;
  // The new state is the best pose there is: it starts the snapshots again.
  window_.clear();
  pending_ = {};
  good_ = {};
  last_snapshot_ = Timestamp::invalid();
  status_.diverged = false;
  const estimation::EstimatorHealth& h = estimator.health();
  repairs_seen_ = h.covariance_repairs;
  nis_count_seen_ = h.nis_count;
  nis_sum_seen_ = h.nis_mean * static_cast<double>(h.nis_count);
  gated_seen_ = h.gated;
  faults_seen_ = h.faults;
}

bool IntegrityMonitor::vision_suspended(Timestamp now) const noexcept {
  return config_.policy == ResetPolicy::kDeadReckoning && last_reset_.valid() &&
         (now - last_reset_).seconds_f() < config_.dead_reckoning_s;
}

}  // namespace cairn::integrity
