// The estimator facade: predict, batched update, landmark lifecycle, rigid-body hooks, health (spec §6.5).
#include "cairn/estimation/estimator.hpp"

#include <algorithm>
#include <cmath>

#include <Eigen/Cholesky>

namespace cairn::estimation {

Status Estimator::init(const EstimatorConfig& config, const CameraRig& rig) {
  if (config.robot_dim < robot::kPoseDim || config.robot_dim > kMaxRobotDim || config.capacity > kStateCeiling ||
      config.capacity < config.robot_dim || rig.projection == nullptr || config.max_landmarks > kMaxLandmarks ||
      !(config.rho0 > 0.0) || !(config.sigma_rho > 0.0)) {
    return Status::kConfig;
  }
  for (int i = 0; i < config.robot_dim; ++i) {
    if (!(config.p0_diag[static_cast<std::size_t>(i)] >= 0.0)) return Status::kConfig;
  }
  config_ = config;
  rig_ = rig;
  if (const Status s = state_.init(config.capacity); !ok(s)) return s;
  prediction_.x.resize(config.robot_dim);
  prediction_.f.resize(config.robot_dim, config.robot_dim);
  prediction_.q.resize(config.robot_dim, config.robot_dim);
  reset_to_safe_state();
  health_ = EstimatorHealth{};
  refresh_counts();
  return Status::kOk;
}

void Estimator::reset_to_safe_state() noexcept {
  RobotMatrix p0 = RobotMatrix::Zero(config_.robot_dim, config_.robot_dim);
  for (int i = 0; i < config_.robot_dim; ++i) p0(i, i) = config_.p0_diag[static_cast<std::size_t>(i)];
  (void)state_.reset(config_.x0.data(), view(p0));
  landmarks_.clear();
  pool_.clear();
  audit_.restart();
  refresh_counts();
}

Status Estimator::restart(const double* robot_x, const ConstMatrixView& robot_p) noexcept {
  reset_to_safe_state();
  clear_fault();
  if (robot_x == nullptr) return Status::kOk;
  if (robot_p.rows() != config_.robot_dim || robot_p.cols() != config_.robot_dim) return Status::kInvalidInput;
  return state_.reset(robot_x, robot_p);
}

PointQuaternion Estimator::robot_pose() const noexcept {
  PointQuaternion e;
  e.t = state_.segment<3>(robot::kPosition);
  e.q = state_.segment<4>(robot::kQuaternion);
  return e;
}

const LandmarkEntry* Estimator::landmark(LandmarkId id) const noexcept {
  const int i = landmarks_.find(id);
  return i < 0 ? nullptr : &landmarks_.at(i);
}

void Estimator::refresh_counts() noexcept {
  for (int t = 0; t < kLandmarkTypeCount; ++t) {
    health_.landmarks_by_type[static_cast<std::size_t>(t)] = landmarks_.count(static_cast<LandmarkType>(t));
  }
}

bool Estimator::room_for(int w) const noexcept {
  return creation_enabled_ && landmarks_.size() < config_.max_landmarks && !landmarks_.full() &&
         state_.dim() + w <= state_.capacity();
}

bool Estimator::state_finite() const noexcept {
  const int n = state_.dim();
  bool finite = true;
  for (int i = 0; i < n; ++i) finite = finite && std::isfinite(state_.mean_data()[i]) && state_.cov(i, i) > 0.0;
  return finite;
}

void Estimator::enter_fault() noexcept {
  ++health_.faults;
  health_.fault_latched = true;
  reset_to_safe_state();
}

void Estimator::after_state_change(int instability) noexcept {
  // O(n) every time; the O(n²) checks only when the fused instability check or the O(n) one flags something.
  bool finite = true;
  for (int i = 0; i < state_.dim(); ++i) finite = finite && std::isfinite(state_.mean_data()[i]);
  if (instability > 0 || !state_finite()) {
    ++health_.instability_events;
    if (finite) {
      const int changed = state_.repair_correlations(config_.min_variance);
      health_.repaired_entries += static_cast<std::uint64_t>(changed);
      health_.covariance_repairs += changed > 0 ? 1U : 0U;
    }
    // A non-finite state cannot be repaired: fault and restart from the configured safe state.
    if (!finite || !state_.sane()) enter_fault();
  }
}

Status Estimator::predict(const MotionModel& model, const MotionInput& input, double dt) noexcept {
  const int rd = config_.robot_dim;
  if (model.robot_dim() != rd || !std::isfinite(dt) || dt < 0.0 || input.dim < 0 || input.dim > kMaxControlDim) {
    ++health_.rejected_inputs;
    return Status::kInvalidInput;
  }
  for (int i = 0; i < input.dim; ++i) {
    if (!std::isfinite(input.u[static_cast<std::size_t>(i)])) {
      ++health_.rejected_inputs;
      return Status::kInvalidInput;
    }
  }
  // A state that is already non-finite (an upset, a bug) is a fault, not a bad input.
  if (!state_finite()) {
    enter_fault();
    return Status::kNumerical;
  }
  const Eigen::Map<const Eigen::VectorXd> xr(state_.mean_data(), rd);
  if (const Status s = model.predict(xr, input, dt, prediction_); !ok(s)) {
    ++health_.rejected_inputs;
    return s;
  }
  if (!prediction_.x.allFinite() || !prediction_.f.allFinite() || !prediction_.q.allFinite()) {
    ++health_.rejected_inputs;
    return Status::kInvalidInput;
  }
  const ConstMatrixView q = view(prediction_.q);
  if (const Status s = state_.transform_block(0, rd, rd, view(prediction_.f), prediction_.x.data(), &q); !ok(s)) {
    return s;
  }
  ++health_.predictions;
  after_state_change(0);
  return Status::kOk;
}

Status Estimator::update(std::span<const PointObservation> points, std::span<const MeasurementBlock> extra,
                         UpdateResult* result_out) noexcept {
  ++frame_;
  int nb = 0;
  int np = 0;  // point blocks
  // Build the point blocks; non-finite observations never reach the state.
  for (std::size_t pi = 0; pi < points.size(); ++pi) {
    const PointObservation& ob = points[pi];
    if (nb >= kMaxMeasurementBlocks) {
      ++health_.overflow;
      continue;
    }
    if (!ob.z.allFinite() || !ob.r.allFinite()) {
      ++health_.rejected_inputs;
      continue;
    }
    const int li = landmarks_.find(ob.id);
    if (li < 0) {
      ++health_.unknown_landmarks;
      continue;
    }
    LandmarkEntry& e = landmarks_.at(li);
    MeasurementBlock& block = blocks_[static_cast<std::size_t>(nb)];
    const Status s = e.held ? held_sighting(e, ob, block)
                            : make_point_block(state_, e, rig_, ob.z, ob.r, block, config_.second_order_inverse_depth);
    if (e.held && s == Status::kNotFound) {
      ++health_.held_sightings;
      continue;
    }
    if (s == Status::kOk) {
      block_source_[static_cast<std::size_t>(nb)] = static_cast<int>(pi);
      ++nb;
      ++np;
    } else if (s == Status::kInvalidInput) {
      ++health_.rejected_inputs;
    }
  }
  for (const MeasurementBlock& b : extra) {
    if (nb >= kMaxMeasurementBlocks) {
      ++health_.overflow;
      continue;
    }
    block_source_[static_cast<std::size_t>(nb)] = -1;
    blocks_[static_cast<std::size_t>(nb++)] = b;
  }
  // Quaternions to normalise: the robot's and every rigid body's.
  std::array<int, 1 + kMaxLandmarks> quats{};
  int nq = 0;
  quats[static_cast<std::size_t>(nq++)] = robot::kQuaternion;
  for (const LandmarkEntry& e : landmarks_.entries()) {
    if (e.type == LandmarkType::kRigidBody) quats[static_cast<std::size_t>(nq++)] = e.offset + rigid_body::kQuaternion;
  }
  const std::span<const int> quat_span(quats.data(), static_cast<std::size_t>(nq));
  UpdateResult result;
  const bool iterate = config_.update_iterations > 1 && np > 0;
  const Status s = iterate ? iterated_update(points, nb, quat_span, result)
                           : batched_update(state_, std::span<const MeasurementBlock>(blocks_.data(), static_cast<std::size_t>(nb)),
                                            quat_span, config_.update, result,
                                            std::span<BlockOutcome>(outcomes_.data(), static_cast<std::size_t>(nb)));
  health_.rejected_inputs += static_cast<std::uint64_t>(result.invalid);
  health_.gated += static_cast<std::uint64_t>(result.gated);
  health_.overflow += static_cast<std::uint64_t>(result.overflow);
  health_.accepted += static_cast<std::uint64_t>(result.accepted);
  if (result_out != nullptr) *result_out = result;
  if (!ok(s)) {
    ++health_.numerical_failures;
    return s;
  }
  ++health_.updates;
  if (!iterate) record_outcomes(nb);
  after_state_change(result.instability);
  return Status::kOk;
}

// The NIS running mean (per dof) and the landmark hits of blocks_[0, nb) from outcomes_ (the prior's gate).
void Estimator::record_outcomes(int nb) noexcept {
  for (int i = 0; i < nb; ++i) {
    const BlockOutcome& o = outcomes_[static_cast<std::size_t>(i)];
    if (!o.accepted) continue;
    const MeasurementBlock& b = blocks_[static_cast<std::size_t>(i)];
    ++health_.nis_count;
    const double nis_per_dof = o.nis / b.chi2_dof;
    health_.nis_mean += (nis_per_dof - health_.nis_mean) / static_cast<double>(health_.nis_count);
    health_.nis_period_max = std::max(health_.nis_period_max, nis_per_dof);
    const int li = landmarks_.find(b.landmark);
    if (li >= 0) {
      LandmarkEntry& e = landmarks_.at(li);
      if (e.held) {  // its release block was accepted: an ordinary landmark from now on
        e.held = false;
        ++health_.releases;
      }
      if (e.last_hit_frame != frame_) {
        ++e.hits;
        e.consecutive_misses = 0;
        e.last_hit_frame = frame_;
      }
    }
  }
}

// The iterated EKF over blocks_[0, nb) (EstimatorConfig::update_iterations). Pass 0 gates at the prior x⁻ and moves
// the mean only; the accepted blocks are kept, the rejected ones dropped. Each further pass relinearises the point
// blocks at the current mean x_i, writes their residual against x⁻ (z − h(x_i) − H_i (x⁻ − x_i)), and starts again
// from x⁻; the last pass updates P too. A block that cannot be relinearised (its point left the image) keeps its
// previous linearisation, which is still a valid one against x⁻. The NIS and landmark hits of the accepted blocks
// (their pass-0 outcomes) are recorded only when every pass succeeded. On a numerical failure the mean goes back
// to x⁻, P is unchanged and nothing is recorded.
Status Estimator::iterated_update(std::span<const PointObservation> points, int nb, std::span<const int> quats,
                                  UpdateResult& result) noexcept {
  const int n = state_.dim();
  double* x = state_.mean_data();
  double* x0 = state_.workspace_prior();
  std::copy(x, x + n, x0);
  UpdateConfig inner = config_.update;
  inner.update_covariance = false;
  Status s = batched_update(state_, std::span<const MeasurementBlock>(blocks_.data(), static_cast<std::size_t>(nb)), quats,
                            inner, result, std::span<BlockOutcome>(outcomes_.data(), static_cast<std::size_t>(nb)));
  if (!ok(s)) {
    std::copy(x0, x0 + n, x);
    return s;
  }
  if (result.accepted == 0) return Status::kOk;
  // Keep the accepted blocks with their pass-0 outcomes; they are recorded once the update has succeeded.
  int na = 0;
  for (int i = 0; i < nb; ++i) {
    if (!outcomes_[static_cast<std::size_t>(i)].accepted) continue;
    if (na != i) {
      blocks_[static_cast<std::size_t>(na)] = blocks_[static_cast<std::size_t>(i)];
      block_source_[static_cast<std::size_t>(na)] = block_source_[static_cast<std::size_t>(i)];
      outcomes_[static_cast<std::size_t>(na)] = outcomes_[static_cast<std::size_t>(i)];
    }
    ++na;
  }
  inner.gate = false;
  const int passes = std::min(config_.update_iterations, kMaxUpdateIterations);
  const std::span<const MeasurementBlock> accepted(blocks_.data(), static_cast<std::size_t>(na));
  for (int pass = 1; pass < passes; ++pass) {
    // Relinearise at x_i (the mean now).
    MeasurementBlock fresh;
    for (int i = 0; i < na; ++i) {
      const int src = block_source_[static_cast<std::size_t>(i)];
      if (src < 0) continue;
      const PointObservation& ob = points[static_cast<std::size_t>(src)];
      const int li = landmarks_.find(ob.id);
      if (li < 0 || !ok(make_point_block(state_, landmarks_.at(li), rig_, ob.z, ob.r, fresh, config_.second_order_inverse_depth))) continue;
      int col = 0;
      for (int sg = 0; sg < fresh.segment_count; ++sg) {
        const auto& seg = fresh.segments[static_cast<std::size_t>(sg)];
        for (int c = 0; c < seg.width; ++c) {
          const double dx = x0[seg.offset + c] - x[seg.offset + c];
          for (int r = 0; r < fresh.dim; ++r) fresh.residual[r] -= fresh.h(r, col + c) * dx;
        }
        col += seg.width;
      }
      blocks_[static_cast<std::size_t>(i)] = fresh;
    }
    const bool last = pass + 1 == passes;
    std::copy(x0, x0 + n, x);
    UpdateResult step;
    inner.update_covariance = last;
    s = batched_update(state_, accepted, quats, inner, step, {});
    if (!ok(s)) {
      std::copy(x0, x0 + n, x);
      return s;
    }
    result.instability = step.instability;
  }
  record_outcomes(na);
  return Status::kOk;
}

void Estimator::mark_missed(std::span<const LandmarkId> ids) noexcept {
  for (LandmarkId id : ids) {
    const int li = landmarks_.find(id);
    if (li < 0) continue;
    LandmarkEntry& e = landmarks_.at(li);
    ++e.misses;
    ++e.consecutive_misses;
  }
}

// A held landmark's two-view triangulation: ρ along its first ray (anchor and bearing kept, the robot at its
// estimate) that best reprojects onto ob.z, by Gauss-Newton from the prior ρ; its σ from this sighting's R alone.
// Released when σ ≤ release_sigma_ratio · max(ρ, ρ0), i.e. when this one update fixes the depth, and ρ is not
// confidently behind the anchor; the block is then linearised at max(ρ, 0). The prior ρ0 ± σ_ρ is left out of the
// triangulation: the release point must come from the rays, not from the guess.
Status Estimator::held_sighting(LandmarkEntry& e, const PointObservation& ob, MeasurementBlock& out) noexcept {
  constexpr int kIterations = 8;
  constexpr int kRho = inverse_depth::kInverseDistance;
  const Eigen::Matrix2d w = ob.r.inverse();
  if (!w.allFinite()) return Status::kInvalidInput;
  const PointQuaternion pose = robot_pose();
  const Vector6d prior = state_.segment<6>(e.offset);
  Vector6d id = prior;
  double info = 0.0;
  for (int it = 0; it < kIterations; ++it) {
    Eigen::Vector2d zh;
    Matrix26d h_id;
    if (!predict_inverse_depth_point(rig_, pose, id, zh, nullptr, &h_id)) return Status::kNotFound;
    const Eigen::Vector2d hr = h_id.col(kRho);
    info = hr.dot(w * hr);
    if (!(info > 0.0) || !std::isfinite(info)) return Status::kNotFound;
    id[kRho] += hr.dot(w * (ob.z - zh)) / info;
  }
  const double sigma = 1.0 / std::sqrt(info);
  const double rho = id[kRho];
  e.held_rho = rho;
  e.held_sigma = sigma;
  if (!std::isfinite(rho) || sigma > config_.release_sigma_ratio * std::max(rho, prior[kRho])) return Status::kNotFound;
  if (rho + config_.mirrored_sigmas * sigma < 0.0) return Status::kNotFound;
  id[kRho] = std::max(rho, 0.0);
  return make_inverse_depth_block_at(state_, e, rig_, ob.z, ob.r, id, out);
}

Status Estimator::predict_point(LandmarkId id, const Eigen::Matrix2d& r, Eigen::Vector2d& z,
                                Eigen::Matrix2d& s) const noexcept {
  const int li = landmarks_.find(id);
  if (li < 0) return Status::kNotFound;
  MeasurementBlock b;
  const Status st = make_point_block(state_, landmarks_.at(li), rig_, Eigen::Vector2d::Zero(), r, b,
                                     config_.second_order_inverse_depth);
  if (!ok(st)) return st;
  z = -b.residual.head<2>();
  // S = H P Hᵀ + R on the block's own segments.
  const int w = b.total_width();
  Eigen::Matrix<double, MeasurementBlock::kMaxColumns, MeasurementBlock::kMaxColumns> p;
  int ci = 0;
  for (int sa = 0; sa < b.segment_count; ++sa) {
    for (int i = 0; i < b.segments[static_cast<std::size_t>(sa)].width; ++i, ++ci) {
      int cj = 0;
      for (int sb = 0; sb < b.segment_count; ++sb) {
        for (int j = 0; j < b.segments[static_cast<std::size_t>(sb)].width; ++j, ++cj) {
          p(ci, cj) = state_.cov(b.segments[static_cast<std::size_t>(sa)].offset + i,
                                 b.segments[static_cast<std::size_t>(sb)].offset + j);
        }
      }
    }
  }
  const auto h = b.h.topLeftCorner(2, w);
  Eigen::Matrix<double, 2, MeasurementBlock::kMaxColumns> hp;
  hp.leftCols(w).noalias() = h.lazyProduct(p.topLeftCorner(w, w));
  s.noalias() = hp.leftCols(w).lazyProduct(h.transpose());
  s += b.r.topLeftCorner<2, 2>();  // r, with the second-order term when configured
  return Status::kOk;
}

Result<LandmarkId> Estimator::add_inverse_depth_landmark(const Eigen::Vector2d& z, const Eigen::Matrix2d& r,
                                                         const Descriptor& descriptor) noexcept {
  return add_inverse_depth_landmark(z, r, descriptor, config_.rho0, config_.sigma_rho);
}

Result<LandmarkId> Estimator::add_inverse_depth_landmark(const Eigen::Vector2d& z, const Eigen::Matrix2d& r,
                                                         const Descriptor& descriptor, double rho0,
                                                         double sigma_rho) noexcept {
  if (!z.allFinite() || !r.allFinite() || !(rho0 > 0.0) || !(sigma_rho > 0.0) || !std::isfinite(rho0) ||
      !std::isfinite(sigma_rho)) {
    ++health_.rejected_inputs;
    return Status::kInvalidInput;
  }
  constexpr int w = landmark_dim(LandmarkType::kInverseDepth);
  if (!room_for(w)) return Status::kFull;
  InverseDepthInit init;
  if (!inverse_depth_init(rig_, robot_pose(), z, r, rho0, sigma_rho, init)) {
    return Status::kNumerical;
  }
  const std::array<StateSegment, 1> src{StateSegment{robot::kPosition, robot::kPoseDim}};
  const ConstMatrixView noise = view(init.noise);
  const int offset = state_.dim();
  if (const Status s = state_.append_linear(w, init.id.data(), src, view(init.j_pose), nullptr, &noise); !ok(s)) {
    return s;
  }
  LandmarkEntry* e = landmarks_.append(LandmarkType::kInverseDepth, offset);
  e->descriptor = descriptor;
  e->created_frame = frame_;
  e->hits = 1;  // the sighting that created it
  e->last_hit_frame = frame_;
  e->held = config_.release_sigma_ratio > 0.0;
  refresh_counts();
  return e->id;
}

Result<LandmarkId> Estimator::add_xyz_landmark(const Eigen::Vector3d& p, const Eigen::Matrix3d& cov,
                                               const Descriptor& descriptor) noexcept {
  if (!p.allFinite() || !cov.allFinite()) {
    ++health_.rejected_inputs;
    return Status::kInvalidInput;
  }
  constexpr int w = landmark_dim(LandmarkType::kXyz);
  if (!room_for(w)) return Status::kFull;
  const Eigen::Matrix<double, 3, 1> j0 = Eigen::Matrix<double, 3, 1>::Zero();
  const std::array<StateSegment, 1> src{StateSegment{robot::kPosition, 1}};
  const ConstMatrixView pn = view(cov);
  const int offset = state_.dim();
  if (const Status s = state_.append_linear(w, p.data(), src, view(j0), &pn, nullptr); !ok(s)) return s;
  LandmarkEntry* e = landmarks_.append(LandmarkType::kXyz, offset);
  e->descriptor = descriptor;
  e->created_frame = frame_;
  refresh_counts();
  return e->id;
}

Status Estimator::remove_at(int index) noexcept {
  const LandmarkEntry& e = landmarks_.at(index);
  state_.remove(e.offset, e.dim());
  if (e.rigid_body_slot >= 0) pool_.release(e.rigid_body_slot);
  landmarks_.remove(index);
  ++health_.deleted;
  refresh_counts();
  return Status::kOk;
}

Status Estimator::remove_landmark(LandmarkId id) noexcept {
  const int li = landmarks_.find(id);
  if (li < 0) return Status::kNotFound;
  return remove_at(li);
}

Status Estimator::convert_to_xyz(LandmarkId id) noexcept {
  const int li = landmarks_.find(id);
  if (li < 0) return Status::kNotFound;
  const LandmarkEntry& e = landmarks_.at(li);
  if (e.type != LandmarkType::kInverseDepth) return Status::kInvalidInput;
  const Vector6d q = state_.segment<6>(e.offset);
  if (!(q[inverse_depth::kInverseDistance] > 0.0)) return Status::kOutOfRange;
  const Eigen::Vector3d p = inverse_depth_point(q);
  const Matrix36d j = d_inverse_depth_point(q);
  if (const Status s = state_.transform_block(e.offset, 6, 3, view(j), p.data(), nullptr); !ok(s)) return s;
  landmarks_.change_type(li, LandmarkType::kXyz);
  ++health_.id_to_xyz;
  refresh_counts();
  return Status::kOk;
}

Status Estimator::end_frame() noexcept {
  // Step 5: ID → XYZ once the depth is well constrained (linearity index, spec §6.3).
  // σ_ρ is taken conditional on the robot pose: the marginal σ_ρ also holds the map's common scale (and gauge)
  // uncertainty, which a monocular map never loses, and along which the projection is exactly invariant, so it
  // is no measure of the measurement's non-linearity. With the marginal, L_d can stay above the threshold for
  // a whole run (observed in the paper's simulation: no conversion at all in 2,800 frames).
  const Eigen::Vector3d centre = robot_pose().transop(rig_.eta_robot_cam.t);
  Eigen::Matrix<double, robot::kPoseDim, robot::kPoseDim> p_pose =
      state_.cov_block<robot::kPoseDim, robot::kPoseDim>(robot::kPosition, robot::kPosition);
  // The quaternion block is singular along q after normalisation: a relative jitter keeps the solve defined.
  p_pose.diagonal().array() += 1e-9 * std::max(p_pose.diagonal().maxCoeff(), config_.min_variance);
  const Eigen::LDLT<Eigen::Matrix<double, robot::kPoseDim, robot::kPoseDim>> pose_ldlt(p_pose);
  for (int i = 0; i < landmarks_.size(); ++i) {
    const LandmarkEntry& e = landmarks_.at(i);
    if (e.type != LandmarkType::kInverseDepth || e.held) continue;
    const int rho = e.offset + inverse_depth::kInverseDistance;
    const Eigen::Matrix<double, robot::kPoseDim, 1> p_pose_rho =
        state_.cov_block<robot::kPoseDim, 1>(robot::kPosition, rho);
    const double conditional = state_.cov(rho, rho) - p_pose_rho.dot(pose_ldlt.solve(p_pose_rho));
    const double sigma_rho = std::sqrt(std::max(0.0, conditional));
    const double ld = inverse_depth_linearity_index(state_.segment<6>(e.offset), sigma_rho, centre);
    if (ld < config_.linearity_threshold) (void)convert_to_xyz(e.id);
  }
  // The mirrored branch: an inverse-depth landmark confidently behind its anchor (ρ + kσ_ρ < 0, marginal σ_ρ).
  health_.mirrored_now = 0;
  if (config_.mirrored_sigmas > 0.0) {
    for (int i = landmarks_.size() - 1; i >= 0; --i) {
      if (!behind_anchor(landmarks_.at(i))) continue;
      ++health_.mirrored_now;
      // Removal hands the feature back to initialisation; where none can follow (creation off, as after the
      // paper's "constrain to K landmarks"), the landmark is only counted: removing it would only lose the map.
      if (config_.remove_mirrored && creation_enabled_ && ok(remove_at(i))) ++health_.mirrored_removed;
    }
    health_.mirrored_max = std::max(health_.mirrored_max, health_.mirrored_now);
    health_.mirrored_frames += health_.mirrored_now > 0 ? 1U : 0U;
  }
  // Step 8: delete landmarks that were expected but missed too often (bounded: at most one pass).
  for (int i = landmarks_.size() - 1; i >= 0; --i) {
    const LandmarkEntry& e = landmarks_.at(i);
    if (e.type == LandmarkType::kRigidBody && !config_.delete_rigid_bodies) continue;
    if (e.consecutive_misses >= config_.delete_after_misses) (void)remove_at(i);
  }
  audit_covariance();
  return Status::kOk;
}

bool Estimator::behind_anchor(const LandmarkEntry& e) const noexcept {
  if (e.type != LandmarkType::kInverseDepth || !(config_.mirrored_sigmas > 0.0)) return false;
  const int rho = e.offset + inverse_depth::kInverseDistance;
  return state_.mean_data()[rho] + config_.mirrored_sigmas * std::sqrt(std::max(0.0, state_.cov(rho, rho))) < 0.0;
}

void Estimator::audit_covariance() noexcept {
  const CovarianceAuditReport r = audit_.run(state_, landmarks_, config_.robot_dim, config_.audit);
  health_.covariance_slices_checked += static_cast<std::uint64_t>(r.slices);
  health_.covariance_repairs += static_cast<std::uint64_t>(r.repairs);
  health_.covariance_sweeps += r.sweep_done ? 1U : 0U;
  if (r.slices > 0) health_.covariance_min_pivot = std::min(health_.covariance_min_pivot, r.min_pivot);
  // A NaN or an infinity cannot be repaired: the estimator's fault path restarts from the safe state.
  if (r.not_finite > 0) enter_fault();
}

double Estimator::position_trace(const LandmarkEntry& e) const noexcept {
  if (e.type == LandmarkType::kInverseDepth) {
    const Vector6d q = state_.segment<6>(e.offset);
    const Matrix36d j = d_inverse_depth_point(q);
    const Eigen::Matrix<double, 6, 6> p = state_.cov_block<6, 6>(e.offset, e.offset);
    return (j * p * j.transpose()).trace();
  }
  const Eigen::Matrix3d p = state_.cov_block<3, 3>(e.offset, e.offset);
  return p.trace();
}

Status Estimator::constrain_landmarks(int k, ConstrainPolicy policy) noexcept {
  if (k < 0) return Status::kOutOfRange;
  if (policy == ConstrainPolicy::kRigidBodiesOnly) {
    for (int i = landmarks_.size() - 1; i >= 0; --i) {
      if (landmarks_.at(i).type != LandmarkType::kRigidBody) (void)remove_at(i);
    }
  }
  // Repeatedly drop the worst (largest trace) until K remain: O(L²) over ≤ kMaxLandmarks, bounded.
  while (landmarks_.size() > k) {
    int worst = 0;
    double worst_trace = -1.0;
    for (int i = 0; i < landmarks_.size(); ++i) {
      const double t = position_trace(landmarks_.at(i));
      if (!(t <= worst_trace)) {
        worst_trace = t;
        worst = i;
      }
    }
    (void)remove_at(worst);
  }
  creation_enabled_ = false;
  return Status::kOk;
}

int Estimator::confirmed_xyz_points(std::span<LandmarkId> out) const noexcept {
  int n = 0;
  for (const LandmarkEntry& e : landmarks_.entries()) {
    if (e.type == LandmarkType::kXyz && e.confirmed(config_.confirm_hits) && n < static_cast<int>(out.size())) {
      out[static_cast<std::size_t>(n++)] = e.id;
    }
  }
  return n;
}

Result<LandmarkId> Estimator::fuse_points_into_rigid_body(std::span<const LandmarkId> points,
                                                          const PointQuaternion& eta_map_land,
                                                          const Eigen::Matrix<double, 7, 7>& p77,
                                                          const ConstMatrixView& j_p,
                                                          const RigidBodyShape& shape) noexcept {
  const int np = static_cast<int>(points.size());
  if (np < 3 || np > kMaxBodyPoints || j_p.rows() != 7 || j_p.cols() != 3 * np || shape.point_count < 0 ||
      shape.point_count > kMaxBodyPoints || !eta_map_land.vector().allFinite() || !p77.allFinite() ||
      !j_p.allFinite()) {
    ++health_.rejected_inputs;
    return Status::kInvalidInput;
  }
  std::array<StateSegment, kMaxBodyPoints> src{};
  for (int i = 0; i < np; ++i) {
    const int li = landmarks_.find(points[static_cast<std::size_t>(i)]);
    if (li < 0 || landmarks_.at(li).type != LandmarkType::kXyz) return Status::kNotFound;
    for (int k = 0; k < i; ++k) {
      if (points[static_cast<std::size_t>(k)] == points[static_cast<std::size_t>(i)]) return Status::kInvalidInput;
    }
    src[static_cast<std::size_t>(i)] = StateSegment{landmarks_.at(li).offset, 3};
  }
  // The new block goes at the end before the points are removed, so it needs 7 free states.
  if (landmarks_.full() || state_.dim() + 7 > state_.capacity()) return Status::kFull;
  const int slot = pool_.acquire();
  if (slot < 0) return Status::kFull;
  const ConstMatrixView pn = view(p77);
  const Vector7d x7 = eta_map_land.vector();
  const int offset = state_.dim();
  // P_7o = J_p P_po (Eq. 17), P_77 as given (Eqs. 15/18 or 24–26).
  if (const Status s = state_.append_linear(7, x7.data(), std::span<const StateSegment>(src.data(), static_cast<std::size_t>(np)),
                                            j_p, &pn, nullptr);
      !ok(s)) {
    pool_.release(slot);
    return s;
  }
  LandmarkEntry* e = landmarks_.append(LandmarkType::kRigidBody, offset);
  e->rigid_body_slot = slot;
  e->created_frame = frame_;
  e->hits = config_.confirm_hits;
  pool_.shape(slot) = shape;
  const LandmarkId id = e->id;
  for (LandmarkId pid : points) {
    const int li = landmarks_.find(pid);
    if (li >= 0) {
      (void)remove_at(li);
      --health_.deleted;  // fused, not deleted
    }
  }
  ++health_.rigid_bodies_created;
  refresh_counts();
  return id;
}

const RigidBodyShape* Estimator::rigid_body_shape(LandmarkId id) const noexcept {
  const LandmarkEntry* e = landmark(id);
  return (e == nullptr || e->rigid_body_slot < 0) ? nullptr : &pool_.shape(e->rigid_body_slot);
}

RigidBodyShape* Estimator::rigid_body_shape(LandmarkId id) noexcept {
  const int li = landmarks_.find(id);
  if (li < 0 || landmarks_.at(li).rigid_body_slot < 0) return nullptr;
  return &pool_.shape(landmarks_.at(li).rigid_body_slot);
}

}  // namespace cairn::estimation
