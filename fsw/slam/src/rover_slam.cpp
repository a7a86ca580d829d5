// The rover's visual EKF-SLAM frame loop (rover_slam.hpp; spec §6.5, §9.9, §9.13). Every loop below is bounded by
// a fixed table size (landmarks, predictions, features, hypotheses); nothing allocates after init().
#include "cairn/slam/rover_slam.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include <Eigen/Cholesky>
#include <Eigen/LU>

namespace cairn::slam {
using namespace estimation;  // the filter this pipeline drives
namespace {

bool finite_input(const RoverInput& u) noexcept {
  return std::isfinite(u.forward_speed) && std::isfinite(u.wheel_yaw_rate) && u.gyro.allFinite();
}

Eigen::Vector2d feature_z(const vision::FeatureFrame& f, int i) noexcept {
  const vision::Feature& ft = f.features[static_cast<std::size_t>(i)];
  return {static_cast<double>(ft.x), static_cast<double>(ft.y)};
}

// Default initial variances of the 16 robot states for entries the caller left at zero: the start pose is the
// gauge (near zero), the rover starts nearly at rest, the gyro bias is the datasheet's turn-on bias.
constexpr std::array<double, kRoverDim> kDefaultP0{1e-10, 1e-10, 1e-10, 1e-10, 1e-10, 1e-10, 1e-10, 1e-4,
                                                   1e-4,  1e-4,  1e-4,  1e-4,  1e-4,  1e-6,  1e-6,  1e-6};

// A 2-row body-point prediction block (spec §4.6, Eqs. 44–45) in the rig's pixels: the body point Δ of the rigid
// body at `offset` (pose `land`) seen from the robot pose; R = R_px + (∂z/∂Δ) P_Δ (∂z/∂Δ)ᵀ.
bool body_point_prediction(const CameraRig& rig, const PointQuaternion& pose, const PointQuaternion& land, int offset,
                           LandmarkId id, const Eigen::Vector3d& delta, const Eigen::Matrix3d& p_delta,
                           const Eigen::Matrix2d& r_pixel, MeasurementBlock& block) noexcept {
  const Eigen::Vector3d l_map = land.transop(delta);
  Eigen::Vector2d z;
  Matrix27d h_pose;
  Matrix23d h_point;
  if (!predict_map_point(rig, pose, l_map, z, &h_pose, &h_point)) return false;
  block.reset(MeasurementKind::kBodyPoint, id, 2, 2);
  const int c0 = block.add_segment(robot::kPosition, robot::kPoseDim);
  const int c1 = block.add_segment(offset, 7);
  block.h.block<2, 7>(0, c0) = h_pose;
  block.h.block<2, 7>(0, c1) = h_point * d_transop_d_eta(land, delta);
  const Matrix23d h_delta = h_point * land.rotation();
  block.r.topLeftCorner<2, 2>() = r_pixel + h_delta * p_delta * h_delta.transpose();
  block.residual.head<2>() = -z;
  return true;
}

PointQuaternion landmark_pose(const EkfState& state, int offset) noexcept {
  PointQuaternion land;
  land.t = state.segment<3>(offset + rigid_body::kPosition);
  land.q = state.segment<4>(offset + rigid_body::kQuaternion);
  return land;
}

}  // namespace

Status RoverSlam::init(const RoverSlamConfig& config, const vision::LensModel& lens,
                       const PointQuaternion& eta_body_camera) {
  initialised_ = false;
  const bool bad = !eta_body_camera.vector().allFinite() || !(eta_body_camera.q.norm() > 0.5) ||
                   !(config.pixel_sigma > 0.0) || !(config.max_step_s > 0.0) || config.max_substeps < 1 ||
                   config.grid_cols < 1 || config.grid_rows < 1 ||
                   config.grid_cols * config.grid_rows > kMaxCells ||
                   config.max_new_per_frame < 0 || config.ransac_max_hypotheses < 1 ||
                   !(config.ransac_threshold_px > 0.0) || !(config.ransac_confidence > 0.0 && config.ransac_confidence < 1.0) ||
                   config.rigid_body.generation.window < 3 || config.rigid_body.generation.window > kMaxBodyPoints ||
                   config.max_point_updates < 0 || lens.params().width <= 0 || lens.params().height <= 0;
  if (bad) return Status::kConfig;
  const bool cv = config.motion == RoverMotion::kConstantVelocity;
  if (cv && !(config.constant_velocity.sigma_v > 0.0 && config.constant_velocity.sigma_omega > 0.0)) {
    return Status::kConfig;
  }
  if (config.lost_min_matches < 0 || config.lost_after_frames < 1 || config.lost_reinit_min_features < 0 ||
      config.tbi_frames < 0 || config.tbi_max_misses < 0 || !(config.tbi_search_radius_px > 0.0) ||
      !valid_relocalisation_config(config.relocalisation) || !(config.lost_reloc_max_depth_ratio > 0.0) ||
      config.lost_recover_min_matches < 0) {
    return Status::kConfig;
  }
  config_ = config;
  config_.estimator.robot_dim = cv ? static_cast<int>(robot::kCameraDim) : kRoverDim;
  for (int i = 0; i < config_.estimator.robot_dim; ++i) {
    double& p = config_.estimator.p0_diag[static_cast<std::size_t>(i)];
    if (!(p > 0.0)) p = kDefaultP0[static_cast<std::size_t>(i)];
  }
  Eigen::Vector4d q0;
  for (int i = 0; i < 4; ++i) q0[i] = config_.estimator.x0[static_cast<std::size_t>(robot::kQuaternion + i)];
  if (!(q0.norm() > 0.5)) return Status::kConfig;
  q0.normalize();
  for (int i = 0; i < 4; ++i) config_.estimator.x0[static_cast<std::size_t>(robot::kQuaternion + i)] = q0[i];

  lens_ = &lens;
  projection_.set_lens(&lens);
  model_ = RoverMotionModel(config_.noise);
  cv_model_ = ConstantVelocityModel(config_.constant_velocity);
  CameraRig rig;
  rig.projection = &projection_;
  rig.eta_robot_cam = eta_body_camera;
  rig.eta_robot_cam.q.normalize();
  if (const Status s = estimator_.init(config_.estimator, rig); !ok(s)) return s;
  r_pixel_ = Eigen::Matrix2d::Identity() * config_.pixel_sigma * config_.pixel_sigma;
  health_ = RoverSlamHealth{};
  last_time_ = Timestamp::invalid();
  last_vision_time_ = Timestamp::invalid();
  last_input_ = RoverInput{};
  rng_ = core::SplitMix64{0x9e3779b97f4a7c15ULL};
  cluster_cursor_ = 0;
  point_descriptor_count_ = 0;
  for (BodyDescriptors& b : body_descriptors_) b.id = kInvalidLandmarkId;
  for (Candidate& c : candidates_) c = Candidate{};
  lost_map_last_id_ = kInvalidLandmarkId;
  initialised_ = true;
  return Status::kOk;
}

const Estimator& RoverSlam::estimator() const noexcept { return estimator_; }
const RoverMotionModel& RoverSlam::motion_model() const noexcept { return model_; }
const MotionModel& RoverSlam::active_model() const noexcept {
  if (config_.motion == RoverMotion::kConstantVelocity) return cv_model_;
  return model_;
}
const RoverSlamHealth& RoverSlam::health() const noexcept { return health_; }

Status RoverSlam::propagate(Timestamp t, const RoverInput& u) noexcept {
  if (!last_time_.valid()) {
    last_time_ = t;  // the first time stamp starts the timeline; the state is the configured start
    return Status::kOk;
  }
  const double dt = (t - last_time_).seconds_f();
  if (!(dt > 0.0)) return Status::kOk;
  const double ratio = std::ceil(dt / config_.max_step_s);
  const int n = ratio >= static_cast<double>(config_.max_substeps) ? config_.max_substeps
                                                                    : std::max(1, static_cast<int>(ratio));
  const double step = dt / n;
  const MotionInput in = make_rover_input(u);
  last_time_ = t;
  for (int i = 0; i < n; ++i) {
    if (const Status s = estimator_.predict(active_model(), in, step); !ok(s)) return s;
  }
  return Status::kOk;
}

Status RoverSlam::predict_to(Timestamp t, const RoverInput& u) noexcept {
  if (!initialised_) return Status::kInvalidInput;
  if (!t.valid() || !finite_input(u) || (last_time_.valid() && t < last_time_)) {
    ++health_.rejected_inputs;
    return Status::kInvalidInput;
  }
  const Status s = propagate(t, u);
  last_input_ = u;
  return s;
}

bool RoverSlam::predict_measurement(const MeasurementBlock& block, Prediction& p, Eigen::Matrix2d& s) const noexcept {
  const EkfState& state = estimator_.state();
  const int w = block.total_width();
  // P over the block's own columns (w ≤ 32) and its robot-pose rows.
  Eigen::Matrix<double, MeasurementBlock::kMaxColumns, MeasurementBlock::kMaxColumns> pb;
  Eigen::Matrix<double, 7, MeasurementBlock::kMaxColumns> pose_rows;
  std::array<int, MeasurementBlock::kMaxColumns> index{};
  int c = 0;
  int pose_col = -1;
  for (int sgm = 0; sgm < block.segment_count; ++sgm) {
    const MeasurementBlock::Segment& sg = block.segments[static_cast<std::size_t>(sgm)];
    if (sg.offset == robot::kPosition && sg.width >= robot::kPoseDim) pose_col = c;
    for (int i = 0; i < sg.width; ++i) index[static_cast<std::size_t>(c++)] = sg.offset + i;
  }
  if (pose_col < 0) return false;
  for (int i = 0; i < w; ++i) {
    for (int j = 0; j <= i; ++j) {
      const double v = state.cov(index[static_cast<std::size_t>(i)], index[static_cast<std::size_t>(j)]);
      pb(i, j) = v;
      pb(j, i) = v;
    }
    for (int r = 0; r < robot::kPoseDim; ++r) pose_rows(r, i) = state.cov(r, index[static_cast<std::size_t>(i)]);
  }
  const auto h = block.h.topLeftCorner(2, w);
  Eigen::Matrix<double, 2, MeasurementBlock::kMaxColumns> hp;
  hp.leftCols(w).noalias() = h.lazyProduct(pb.topLeftCorner(w, w));
  s.noalias() = hp.leftCols(w).lazyProduct(h.transpose());
  s += block.r.topLeftCorner<2, 2>();
  s = 0.5 * (s + s.transpose());
  const double det = s.determinant();
  if (!(det > 0.0) || !(s(0, 0) > 0.0) || !s.allFinite()) return false;
  const Eigen::Matrix<double, 7, 2> pht = pose_rows.leftCols(w).lazyProduct(h.transpose());
  p.k_pose = pht * s.inverse();
  p.h_pose = block.h.block<2, 7>(0, pose_col);
  p.z = -block.residual.head<2>();
  return p.z.allFinite() && p.k_pose.allFinite();
}

int RoverSlam::point_descriptor_index(LandmarkId id) const noexcept {
  int lo = 0;
  int hi = point_descriptor_count_ - 1;
  while (lo <= hi) {  // binary search: ≤ log2(kMaxLandmarks) + 1 steps
    const int mid = lo + (hi - lo) / 2;
    const LandmarkId m = point_descriptors_[static_cast<std::size_t>(mid)].id;
    if (m == id) return mid;
    if (m < id) {
      lo = mid + 1;
    } else {
      hi = mid - 1;
    }
  }
  return -1;
}

const vision::Descriptor256* RoverSlam::point_descriptor(LandmarkId id) const noexcept {
  const int i = point_descriptor_index(id);
  return i < 0 ? nullptr : &point_descriptors_[static_cast<std::size_t>(i)].descriptor;
}

void RoverSlam::remember_matched_descriptors(const vision::FeatureFrame& features, std::uint32_t frame_before) noexcept {
  for (int k = 0; k < match_count_; ++k) {
    const Match& m = matches_[static_cast<std::size_t>(k)];
    const Prediction& p = predictions_[static_cast<std::size_t>(m.prediction)];
    const LandmarkEntry* e = estimator_.landmark(p.id);
    if (e == nullptr || e->last_hit_frame <= frame_before) continue;  // not accepted this frame
    const vision::Descriptor256& d = features.descriptors[static_cast<std::size_t>(m.feature)];
    if (p.body_index < 0) {
      const int i = point_descriptor_index(p.id);
      if (i >= 0) point_descriptors_[static_cast<std::size_t>(i)].recent = d;
    } else if (BodyDescriptors* b = body_descriptors(p.id); b != nullptr && p.body_index < b->count) {
      b->recent[static_cast<std::size_t>(p.body_index)] = d;
    }
  }
}

RoverSlam::BodyDescriptors* RoverSlam::body_descriptors(LandmarkId id) noexcept {
  for (BodyDescriptors& b : body_descriptors_) {
    if (b.id == id && id != kInvalidLandmarkId) return &b;
  }
  return nullptr;
}

void RoverSlam::prune_descriptor_tables() noexcept {
  // Both the estimator's table and the point side table are sorted by id (creation order): one merge pass.
  const std::span<const LandmarkEntry> entries = estimator_.landmarks().entries();
  std::size_t e = 0;
  int kept = 0;
  for (int i = 0; i < point_descriptor_count_; ++i) {
    const PointDescriptor& d = point_descriptors_[static_cast<std::size_t>(i)];
    while (e < entries.size() && entries[e].id < d.id) ++e;
    if (e < entries.size() && entries[e].id == d.id && entries[e].type != LandmarkType::kRigidBody) {
      point_descriptors_[static_cast<std::size_t>(kept++)] = d;
    }
  }
  point_descriptor_count_ = kept;
  for (BodyDescriptors& b : body_descriptors_) {
    if (b.id != kInvalidLandmarkId && estimator_.landmark(b.id) == nullptr) b.id = kInvalidLandmarkId;
  }
}

void RoverSlam::predict_landmarks() noexcept {
  prediction_count_ = 0;
  in_view_.fill(false);
  const EkfState& state = estimator_.state();
  const CameraRig& rig = estimator_.rig();
  const PointQuaternion pose = estimator_.robot_pose();
  const std::span<const LandmarkEntry> entries = estimator_.landmarks().entries();
  const double margin = config_.image_margin_px;
  MeasurementBlock block;
  for (std::size_t i = 0; i < entries.size(); ++i) {
    const LandmarkEntry& e = entries[i];
    if (e.type != LandmarkType::kRigidBody) {
      const vision::Descriptor256* d = point_descriptor(e.id);
      if (d == nullptr) continue;
      if (prediction_count_ >= kMaxPredictions) {
        ++health_.prediction_overflow;
        break;
      }
      if (!ok(make_point_block(state, e, rig, Eigen::Vector2d::Zero(), r_pixel_, block))) continue;
      Prediction& p = predictions_[static_cast<std::size_t>(prediction_count_)];
      Eigen::Matrix2d s;
      if (!predict_measurement(block, p, s) || !lens_->in_image(p.z, margin)) continue;
      p.id = e.id;
      p.table_index = static_cast<int>(i);
      p.body_index = -1;
      vision::LandmarkPrediction& vp = vision_predictions_[static_cast<std::size_t>(prediction_count_)];
      vp.uv = p.z;
      vp.S = s;
      vp.descriptor = *d;
      in_view_[i] = true;
      ++prediction_count_;
      continue;
    }
    const BodyDescriptors* bd = body_descriptors(e.id);
    const RigidBodyShape* shape = estimator_.rigid_body_shape(e.id);
    if (bd == nullptr || shape == nullptr) continue;
    const PointQuaternion land = landmark_pose(state, e.offset);
    const int n = std::min(shape->point_count, bd->count);
    for (int b = 0; b < n; ++b) {
      if (prediction_count_ >= kMaxPredictions) {
        ++health_.prediction_overflow;
        break;
      }
      if (!body_point_prediction(rig, pose, land, e.offset, e.id, shape->body_points[static_cast<std::size_t>(b)],
                                 shape->body_point_covariances[static_cast<std::size_t>(b)], r_pixel_, block)) {
        continue;
      }
      Prediction& p = predictions_[static_cast<std::size_t>(prediction_count_)];
      Eigen::Matrix2d s;
      if (!predict_measurement(block, p, s) || !lens_->in_image(p.z, margin)) continue;
      p.id = e.id;
      p.table_index = static_cast<int>(i);
      p.body_index = b;
      vision::LandmarkPrediction& vp = vision_predictions_[static_cast<std::size_t>(prediction_count_)];
      vp.uv = p.z;
      vp.S = s;
      vp.descriptor = bd->descriptors[static_cast<std::size_t>(b)];
      in_view_[i] = true;
      ++prediction_count_;
    }
  }
}

void RoverSlam::run_ransac() noexcept {
  const int m = match_count_;
  for (int k = 0; k < m; ++k) matches_[static_cast<std::size_t>(k)].inlier = !config_.ransac;
  if (!config_.ransac) return;
  if (m < config_.ransac_min_matches) {
    for (int k = 0; k < m; ++k) matches_[static_cast<std::size_t>(k)].inlier = true;
    return;
  }
  const double thr2 = config_.ransac_threshold_px * config_.ransac_threshold_px;
  int best_count = -1;
  Eigen::Matrix<double, 7, 1> best_dx = Eigen::Matrix<double, 7, 1>::Zero();
  int needed = config_.ransac_max_hypotheses;
  const vision::FeatureFrame* f = current_features_;
  for (int h = 0; h < needed && h < config_.ransac_max_hypotheses; ++h) {
    const int k = static_cast<int>(rng_.next() % static_cast<std::uint64_t>(m));
    const Match& mk = matches_[static_cast<std::size_t>(k)];
    const Prediction& pk = predictions_[static_cast<std::size_t>(mk.prediction)];
    // The pose the single match alone would give (EKF update restricted to the robot pose): Civera's hypothesis.
    const Eigen::Matrix<double, 7, 1> dx = pk.k_pose * (feature_z(*f, mk.feature) - pk.z);
    int count = 0;
    for (int j = 0; j < m; ++j) {
      const Match& mj = matches_[static_cast<std::size_t>(j)];
      const Prediction& pj = predictions_[static_cast<std::size_t>(mj.prediction)];
      const Eigen::Vector2d e = feature_z(*f, mj.feature) - (pj.z + pj.h_pose * dx);
      count += e.squaredNorm() < thr2 ? 1 : 0;
    }
    if (count > best_count) {
      best_count = count;
      best_dx = dx;
      const double eps = static_cast<double>(count) / m;
      if (eps >= 1.0) {
        needed = h + 1;
      } else {
        const double nh = std::log(1.0 - config_.ransac_confidence) / std::log(1.0 - eps);
        needed = nh < config_.ransac_max_hypotheses ? static_cast<int>(std::ceil(nh)) : config_.ransac_max_hypotheses;
      }
    }
  }
  for (int j = 0; j < m; ++j) {
    Match& mj = matches_[static_cast<std::size_t>(j)];
    const Prediction& pj = predictions_[static_cast<std::size_t>(mj.prediction)];
    const Eigen::Vector2d e = feature_z(*f, mj.feature) - (pj.z + pj.h_pose * best_dx);
    mj.inlier = e.squaredNorm() < thr2;
  }
}

Status RoverSlam::update_matches(bool inliers, const vision::FeatureFrame& features, int& accepted) noexcept {
  accepted = 0;
  const EkfState& state = estimator_.state();
  const CameraRig& rig = estimator_.rig();
  const PointQuaternion pose = estimator_.robot_pose();
  int np = 0;
  int ne = 0;
  int rows = 0;
  int submitted = 0;
  MeasurementBlock block;
  Prediction scratch;
  // The rescue pass re-predicts each remaining match from the state after the first update and gates it (χ²).
  const auto rescue_ok = [&](const Match& mt) -> bool {
    const Prediction& p = predictions_[static_cast<std::size_t>(mt.prediction)];
    // The first update leaves the table as it was, unless a fault reset the state: then nothing is rescued.
    if (p.table_index >= estimator_.landmarks().size() || estimator_.landmarks().at(p.table_index).id != p.id) return false;
    const LandmarkEntry& e = estimator_.landmarks().at(p.table_index);
    if (p.body_index < 0) {
      if (!ok(make_point_block(state, e, rig, Eigen::Vector2d::Zero(), r_pixel_, block))) return false;
    } else {
      const RigidBodyShape* shape = estimator_.rigid_body_shape(e.id);
      if (shape == nullptr) return false;
      const auto b = static_cast<std::size_t>(p.body_index);
      if (!body_point_prediction(rig, pose, landmark_pose(state, e.offset), e.offset, e.id, shape->body_points[b],
                                 shape->body_point_covariances[b], r_pixel_, block)) {
        return false;
      }
    }
    Eigen::Matrix2d s;
    if (!predict_measurement(block, scratch, s)) return false;
    const Eigen::Vector2d y = feature_z(features, mt.feature) - scratch.z;
    return y.dot(s.inverse() * y) <= config_.rescue_chi2;
  };
  // Rigid bodies first: a virtual observation carries a whole object. Matches of one body are contiguous
  // (predictions are made body by body and associations come back in prediction order).
  int k = 0;
  while (k < match_count_) {
    const Prediction& p0 = predictions_[static_cast<std::size_t>(matches_[static_cast<std::size_t>(k)].prediction)];
    if (p0.body_index < 0) {
      ++k;
      continue;
    }
    int n = 0;
    int end = k;
    while (end < match_count_ &&
           predictions_[static_cast<std::size_t>(matches_[static_cast<std::size_t>(end)].prediction)].id == p0.id &&
           predictions_[static_cast<std::size_t>(matches_[static_cast<std::size_t>(end)].prediction)].body_index >= 0) {
      const Match& mt = matches_[static_cast<std::size_t>(end)];
      const bool take = inliers ? mt.inlier : (!mt.inlier && rescue_ok(mt));
      if (!inliers && !mt.inlier && !take) ++health_.ransac_rejected;
      if (take && n < kMaxBodyPoints) {
        body_matches_[static_cast<std::size_t>(n)].body_index =
            predictions_[static_cast<std::size_t>(mt.prediction)].body_index;
        body_matches_[static_cast<std::size_t>(n)].uv = feature_z(features, mt.feature);
        ++n;
      }
      ++end;
    }
    k = end;
    if (n == 0) continue;
    RigidBodyMeasurementResult rr;
    if (!ok(rigid_body_observation_blocks(estimator_, p0.id, std::span(body_matches_.data(), static_cast<std::size_t>(n)),
                                          r_pixel_, config_.virtual_observation, config_.form, rb_blocks_, rr))) {
      continue;
    }
    for (int b = 0; b < rr.blocks; ++b) {
      const MeasurementBlock& mb = rb_blocks_[static_cast<std::size_t>(b)];
      if (ne >= kMaxMeasurementBlocks || rows + mb.dim > kMaxMeasurementRows) break;
      extra_blocks_[static_cast<std::size_t>(ne++)] = mb;
      rows += mb.dim;
      if (mb.kind == MeasurementKind::kRigidBodyPose) {
        ++health_.virtual_observations;
      } else {
        ++health_.body_point_blocks;
      }
    }
    submitted += n;
    if (!inliers) health_.rescued += static_cast<std::uint64_t>(n);
  }
  for (int j = 0; j < match_count_; ++j) {
    const Match& mt = matches_[static_cast<std::size_t>(j)];
    const Prediction& p = predictions_[static_cast<std::size_t>(mt.prediction)];
    if (p.body_index >= 0) continue;
    if (np >= config_.max_point_updates || ne + np >= kMaxMeasurementBlocks || rows + 2 > kMaxMeasurementRows) break;
    const bool take = inliers ? mt.inlier : (!mt.inlier && rescue_ok(mt));
    if (!take) {
      if (!inliers && !mt.inlier) ++health_.ransac_rejected;
      continue;
    }
    PointObservation& o = observations_[static_cast<std::size_t>(np++)];
    o.id = p.id;
    o.z = feature_z(features, mt.feature);
    o.r = r_pixel_;
    rows += 2;
    ++submitted;
    if (!inliers) ++health_.rescued;
  }
  if (np == 0 && ne == 0) return Status::kOk;
  UpdateResult result;
  const Status s = estimator_.update(std::span(observations_.data(), static_cast<std::size_t>(np)),
                                     std::span(extra_blocks_.data(), static_cast<std::size_t>(ne)), &result);
  if (!ok(s)) {
    ++health_.update_failures;
    return s;
  }
  accepted = result.accepted;
  health_.gated += static_cast<std::uint64_t>(result.gated);
  health_.rigid_body_updates_accepted +=
      static_cast<std::uint64_t>(result.accepted_by_kind[static_cast<std::size_t>(MeasurementKind::kRigidBodyPose)] +
                                 result.accepted_by_kind[static_cast<std::size_t>(MeasurementKind::kBodyPoint)]);
  if (inliers) health_.last_inliers = static_cast<std::uint32_t>(submitted);
  return Status::kOk;
}

void RoverSlam::make_room(int states_needed) noexcept {
  const int cap = std::min(config_.max_state_dim, estimator_.state().capacity());
  const int max_lm = std::min(config_.estimator.max_landmarks, kMaxLandmarks);
  const int new_landmarks = states_needed > 0 ? (states_needed + 5) / 6 : 0;
  for (int iter = 0; iter < kMaxLandmarks; ++iter) {
    const LandmarkTable& table = estimator_.landmarks();
    if (estimator_.state().dim() + states_needed <= cap && table.size() + new_landmarks <= max_lm) return;
    // Least recently seen landmark out of view; points before rigid bodies (bodies are the long-lived map).
    int victim = -1;
    bool victim_rigid = true;
    std::uint32_t victim_frame = 0;
    for (int i = 0; i < table.size(); ++i) {
      if (in_view_[static_cast<std::size_t>(i)]) continue;
      const LandmarkEntry& e = table.at(i);
      const bool rigid = e.type == LandmarkType::kRigidBody;
      if (victim < 0 || (victim_rigid && !rigid) || (rigid == victim_rigid && e.last_hit_frame < victim_frame)) {
        victim = i;
        victim_rigid = rigid;
        victim_frame = e.last_hit_frame;
      }
    }
    if (victim < 0) return;
    if (!ok(estimator_.remove_landmark(table.at(victim).id))) return;
    for (int i = victim; i + 1 < kMaxLandmarks; ++i) in_view_[static_cast<std::size_t>(i)] = in_view_[static_cast<std::size_t>(i + 1)];
    ++health_.evicted;
  }
}

void RoverSlam::track_candidates(const vision::FeatureFrame& features) noexcept {
  // Each active candidate takes the nearest-in-descriptor unused feature around its last pixel (no EKF prediction
  // exists for it); first come first served, in table order (bounded: candidates x features).
  const double r2 = config_.tbi_search_radius_px * config_.tbi_search_radius_px;
  const std::int32_t max_d = config_.association.max_distance;
  int active = 0;
  for (Candidate& c : candidates_) {
    if (!c.active) continue;
    int best = -1;
    std::int32_t d1 = 257;
    std::int32_t d2 = 257;
    for (int f = 0; f < features.count; ++f) {
      if (feature_used_[static_cast<std::size_t>(f)]) continue;
      if ((feature_z(features, f) - c.z).squaredNorm() > r2) continue;
      const std::int32_t d = vision::hamming(c.descriptor, features.descriptors[static_cast<std::size_t>(f)]);
      if (d < d1) {
        d2 = d1;
        d1 = d;
        best = f;
      } else if (d < d2) {
        d2 = d;
      }
    }
    const bool found = best >= 0 && d1 <= max_d && static_cast<float>(d1) < config_.association.ratio * static_cast<float>(d2);
    if (!found) {
      c.feature = -1;
      if (++c.misses > config_.tbi_max_misses) {
        c.active = false;
        ++health_.candidates_dropped;
      } else {
        ++active;
      }
      continue;
    }
    feature_used_[static_cast<std::size_t>(best)] = true;
    c.misses = 0;
    c.feature = best;
    c.z = feature_z(features, best);
    c.descriptor = features.descriptors[static_cast<std::size_t>(best)];
    ++c.hits;
    ++active;
  }
  health_.last_candidates = static_cast<std::uint32_t>(active);
}

int RoverSlam::promote_candidates(const vision::FeatureFrame& features, int budget) noexcept {
  int created = 0;
  const double min_d2 = config_.min_new_distance_px * config_.min_new_distance_px;
  const double margin = config_.image_margin_px;
  for (Candidate& c : candidates_) {
    if (created >= budget || created >= static_cast<int>(created_z_.size())) break;
    if (!c.active || c.feature < 0 || c.hits <= config_.tbi_frames) continue;
    if (!lens_->in_image(c.z, margin) || point_descriptor_count_ >= kMaxLandmarks) continue;
    bool clear = true;
    for (int i = 0; i < prediction_count_ && clear; ++i) {
      clear = (predictions_[static_cast<std::size_t>(i)].z - c.z).squaredNorm() >= min_d2;
    }
    for (int i = 0; i < created && clear; ++i) clear = (created_z_[static_cast<std::size_t>(i)] - c.z).squaredNorm() >= min_d2;
    if (!clear) continue;  // a landmark already covers it: stays a candidate, dropped when it fades
    const Result<LandmarkId> id = estimator_.add_inverse_depth_landmark(c.z, r_pixel_, Descriptor{});
    if (!id.ok()) continue;
    PointDescriptor& d = point_descriptors_[static_cast<std::size_t>(point_descriptor_count_++)];
    d.id = id.value();
    d.descriptor = features.descriptors[static_cast<std::size_t>(c.feature)];
    d.recent = d.descriptor;
    created_z_[static_cast<std::size_t>(created++)] = c.z;
    c.active = false;
    ++health_.candidates_promoted;
  }
  return created;
}

void RoverSlam::create_landmarks(const vision::FeatureFrame& features) noexcept {
  if (!estimator_.creation_enabled() || config_.max_new_per_frame <= 0) return;
  const bool tbi = config_.tbi_frames > 0;
  const int budget = std::min({config_.max_new_per_frame, config_.target_in_view - prediction_count_,
                               static_cast<int>(created_z_.size())});
  if (budget <= 0) return;
  const int cols = config_.grid_cols;
  const int rows = config_.grid_rows;
  const int cells = cols * rows;
  const int per_cell = std::clamp(config_.new_per_cell, 1, kMaxPerCell);
  const double cw = static_cast<double>(lens_->params().width) / cols;
  const double ch = static_cast<double>(lens_->params().height) / rows;
  const auto cell_of = [&](const Eigen::Vector2d& z) {
    const int cx = std::clamp(static_cast<int>(z.x() / cw), 0, cols - 1);
    const int cy = std::clamp(static_cast<int>(z.y() / ch), 0, rows - 1);
    return cy * cols + cx;
  };
  const auto response = [&](int f) { return features.features[static_cast<std::size_t>(f)].response; };
  std::fill(cell_count_.begin(), cell_count_.begin() + cells, 0);
  std::fill(cell_best_.begin(), cell_best_.begin() + cells * kMaxPerCell, -1);
  for (int i = 0; i < prediction_count_; ++i) {
    ++cell_count_[static_cast<std::size_t>(cell_of(predictions_[static_cast<std::size_t>(i)].z))];
  }
  const double margin = config_.image_margin_px;
  const double min_d2 = config_.min_new_distance_px * config_.min_new_distance_px;
  // Per cell, the per_cell strongest unused features that keep their distance from every predicted landmark.
  for (int f = 0; f < features.count; ++f) {
    if (feature_used_[static_cast<std::size_t>(f)]) continue;
    const Eigen::Vector2d z = feature_z(features, f);
    if (!z.allFinite() || !lens_->in_image(z, margin)) continue;
    const int c = cell_of(z);
    if (cell_count_[static_cast<std::size_t>(c)] >= per_cell) continue;
    int* slot = &cell_best_[static_cast<std::size_t>(c * kMaxPerCell)];
    if (slot[per_cell - 1] >= 0 && !(response(f) > response(slot[per_cell - 1]))) continue;
    bool clear = true;
    for (int i = 0; i < prediction_count_ && clear; ++i) {
      clear = (predictions_[static_cast<std::size_t>(i)].z - z).squaredNorm() >= min_d2;
    }
    for (int i = 0; tbi && i < kMaxCandidates && clear; ++i) {
      const Candidate& cd = candidates_[static_cast<std::size_t>(i)];
      clear = !cd.active || (cd.z - z).squaredNorm() >= min_d2;
    }
    if (!clear) continue;
    int j = per_cell - 1;  // insertion into the cell's sorted short list
    while (j > 0 && (slot[j - 1] < 0 || response(f) > response(slot[j - 1]))) {
      slot[j] = slot[j - 1];
      --j;
    }
    slot[j] = f;
  }
  // Room for the landmarks this frame can make, not for the budget: a black frame evicts nothing.
  int available = 0;
  for (int c = 0; c < cells; ++c) {
    for (int k = 0; k < per_cell; ++k) available += cell_best_[static_cast<std::size_t>(c * kMaxPerCell + k)] >= 0 ? 1 : 0;
  }
  for (int i = 0; tbi && i < kMaxCandidates; ++i) available += candidates_[static_cast<std::size_t>(i)].active ? 1 : 0;
  make_room(6 * std::min(budget, available));
  prune_descriptor_tables();
  int created = tbi ? promote_candidates(features, budget) : 0;
  int started = 0;
  int free_slot = 0;
  // With track-before-integrate the frame may start max_new_per_frame candidates besides its promotions:
  // candidates cost no state, and most of those that fail are clutter that must not starve real features.
  const int limit = tbi ? std::min(created + config_.max_new_per_frame, static_cast<int>(created_z_.size())) : budget;
  // Rank by rank over the cells (every cell's best first), from a rotating cell so that a small budget does not
  // always favour the top of the image.
  const int start = static_cast<int>(health_.frames % static_cast<std::uint64_t>(cells));
  for (int rank = 0; rank < per_cell && created + started < limit; ++rank) {
    for (int ci = 0; ci < cells && created + started < limit; ++ci) {
      const int c = (start + ci) % cells;
      if (cell_count_[static_cast<std::size_t>(c)] + rank >= per_cell) continue;
      const int f = cell_best_[static_cast<std::size_t>(c * kMaxPerCell + rank)];
      if (f < 0) continue;
      const Eigen::Vector2d z = feature_z(features, f);
      bool clear = true;
      for (int i = 0; i < created + started && clear; ++i) clear = (created_z_[static_cast<std::size_t>(i)] - z).squaredNorm() >= min_d2;
      if (!clear || point_descriptor_count_ >= kMaxLandmarks) continue;
      if (tbi) {
        // A candidate, not yet a landmark: it counts against this frame's budget like one.
        while (free_slot < kMaxCandidates && candidates_[static_cast<std::size_t>(free_slot)].active) ++free_slot;
        if (free_slot >= kMaxCandidates) continue;
        Candidate& cd = candidates_[static_cast<std::size_t>(free_slot)];
        cd.active = true;
        cd.hits = 1;
        cd.misses = 0;
        cd.feature = f;
        cd.z = z;
        cd.descriptor = features.descriptors[static_cast<std::size_t>(f)];
        created_z_[static_cast<std::size_t>(created + started)] = z;
        ++started;
        ++health_.candidates_started;
        continue;
      }
      const Result<LandmarkId> id = estimator_.add_inverse_depth_landmark(z, r_pixel_, Descriptor{});
      if (!id.ok()) continue;
      PointDescriptor& d = point_descriptors_[static_cast<std::size_t>(point_descriptor_count_++)];
      d.id = id.value();
      d.descriptor = features.descriptors[static_cast<std::size_t>(f)];
      d.recent = d.descriptor;
      created_z_[static_cast<std::size_t>(created++)] = z;
    }
  }
  health_.landmarks_created += static_cast<std::uint64_t>(created);
}

void RoverSlam::create_rigid_body() noexcept {
  if (!config_.rigid_bodies || !estimator_.creation_enabled()) return;
  const LandmarkTable& table = estimator_.landmarks();
  if (table.count(LandmarkType::kRigidBody) >= std::min(config_.max_rigid_bodies, kMaxRigidBodies)) {
    // Full: the body seen least recently makes room if it has not been seen for a while (a rover drives on; the
    // paper's bodies are permanent because its camera keeps coming back).
    int oldest = -1;
    for (int i = 0; i < table.size(); ++i) {
      if (table.at(i).type != LandmarkType::kRigidBody) continue;
      if (oldest < 0 || table.at(i).last_hit_frame < table.at(oldest).last_hit_frame) oldest = i;
    }
    const std::uint32_t stale = 2 * config_.estimator.delete_after_misses;
    if (oldest < 0 || table.at(oldest).last_hit_frame + stale >= estimator_.frame()) return;
    if (!ok(estimator_.remove_landmark(table.at(oldest).id))) return;
    ++health_.evicted;
    prune_descriptor_tables();
  }
  const RigidBodyGenerationConfig& gen = config_.rigid_body.generation;
  const EkfState& state = estimator_.state();
  const int confirmed = estimator_.confirmed_xyz_points(rb_workspace_.candidates);
  // Candidates: confirmed XYZ points whose position is known well enough to be part of a body's shape.
  int k = 0;
  const double max_var = config_.max_point_sigma_m * config_.max_point_sigma_m;
  for (int i = 0; i < confirmed; ++i) {
    const LandmarkEntry* e = estimator_.landmark(rb_workspace_.candidates[static_cast<std::size_t>(i)]);
    if (e == nullptr || point_descriptor(e->id) == nullptr) continue;
    const Eigen::Matrix3d p = state.cov_block<3, 3>(e->offset, e->offset);
    if (!(p.diagonal().maxCoeff() <= max_var)) continue;
    cluster_ids_[static_cast<std::size_t>(k)] = e->id;
    cluster_positions_[static_cast<std::size_t>(k)] = state.segment<3>(e->offset);
    cluster_offsets_[static_cast<std::size_t>(k)] = e->offset;
    ++k;
  }
  health_.last_rigid_body_candidates = static_cast<std::uint32_t>(k);
  if (k < gen.window) return;
  const CovarianceView pv = CovarianceView::lower(state.cov_data(), state.leading_dimension(), state.dim());
  const double r2 = config_.cluster_radius_m * config_.cluster_radius_m;
  const int seeds = std::min(config_.cluster_seeds_per_frame, k);
  RigidBodyLifecycleWorkspace& ws = rb_workspace_;
  for (int sd = 0; sd < seeds; ++sd) {
    const int seed = (cluster_cursor_ + sd) % k;
    const Eigen::Vector3d centre = cluster_positions_[static_cast<std::size_t>(seed)];
    int n = 0;
    for (int i = 0; i < k; ++i) {
      if ((cluster_positions_[static_cast<std::size_t>(i)] - centre).squaredNorm() > r2) continue;
      ws.candidates[static_cast<std::size_t>(n)] = cluster_ids_[static_cast<std::size_t>(i)];
      ws.positions[static_cast<std::size_t>(n)] = cluster_positions_[static_cast<std::size_t>(i)];
      ws.offsets[static_cast<std::size_t>(n)] = cluster_offsets_[static_cast<std::size_t>(i)];
      ++n;
    }
    if (n < gen.window) continue;
    ++health_.rigid_body_clusters;
    // The best window of the cluster whatever its index (telemetry shows how close clusters come), then the
    // threshold test of §3.
    RigidBodyGenerationConfig any = gen;
    any.threshold = std::numeric_limits<double>::max();
    if (!ok(select_rigid_body_group(std::span<const Eigen::Vector3d>(ws.positions.data(), static_cast<std::size_t>(n)),
                                    std::span<const int>(ws.offsets.data(), static_cast<std::size_t>(n)), pv, any,
                                    ws.group))) {
      ++health_.rigid_body_rejected;
      continue;
    }
    health_.last_rigid_body_var_index = ws.group.var_index;
    if (!(ws.group.var_index < gen.threshold)) {
      ++health_.rigid_body_rejected;
      continue;
    }
    BodyDescriptors* slot = nullptr;
    for (BodyDescriptors& bd : body_descriptors_) {
      if (bd.id == kInvalidLandmarkId) {
        slot = &bd;
        break;
      }
    }
    if (slot == nullptr) return;
    // The members' binary descriptors (this side table's, the estimator's entries hold none) become the body's.
    const int m = ws.group.count;
    BodyDescriptors descriptors;
    descriptors.count = m;
    for (int w = 0; w < m; ++w) {
      const int i =
          point_descriptor_index(ws.candidates[static_cast<std::size_t>(ws.group.members[static_cast<std::size_t>(w)])]);
      const PointDescriptor none{};
      const PointDescriptor& d = i >= 0 ? point_descriptors_[static_cast<std::size_t>(i)] : none;
      descriptors.descriptors[static_cast<std::size_t>(w)] = d.descriptor;
      descriptors.recent[static_cast<std::size_t>(w)] = d.recent;
    }
    const Result<LandmarkId> id = fuse_group_into_rigid_body(estimator_, config_.rigid_body.fusion, pv, ws);
    if (!id.ok()) {
      ++health_.rigid_body_rejected;
      continue;
    }
    *slot = descriptors;
    slot->id = id.value();
    ++health_.rigid_bodies_created;
    cluster_cursor_ = (seed + 1) % k;
    prune_descriptor_tables();
    return;
  }
  cluster_cursor_ = (cluster_cursor_ + seeds) % k;
}

Status RoverSlam::process_frame(Timestamp t, const vision::FeatureFrame& features) noexcept {
  ++health_.frames;
  if (!initialised_) {
    ++health_.frames_dropped;
    return Status::kInvalidInput;
  }
  if (!t.valid() || (last_time_.valid() && t < last_time_) || features.count < 0 ||
      features.count > vision::kMaxFeatures) {
    ++health_.rejected_inputs;
    ++health_.frames_dropped;
    return Status::kInvalidInput;
  }
  if (const Status s = propagate(t, last_input_); !ok(s)) {
    ++health_.frames_dropped;
    return s;
  }
  if (!config_.vision_enabled) {
    ++health_.frames_dropped;
    return Status::kOk;
  }
  current_features_ = &features;
  // Features with a non-finite position never take part (the gate would reject them; creation must too).
  std::fill(feature_used_.begin(), feature_used_.begin() + features.count, false);
  for (int f = 0; f < features.count; ++f) {
    if (!feature_z(features, f).allFinite()) {
      feature_used_[static_cast<std::size_t>(f)] = true;
      ++health_.rejected_features;
    }
  }
  // Lost: the map it had first, through relocalisation. Confirmed, the gated association below recovers at the
  // predicted pose; applied, it runs at the corrected pose, with the relocalisation's inlier features used.
  const RelocalisationOutcome relocalised =
      health_.lost && config_.lost_relocalise ? relocalise(features) : RelocalisationOutcome::kFailed;
  predict_landmarks();
  health_.predicted_in_view += static_cast<std::uint64_t>(prediction_count_);
  health_.last_in_view = static_cast<std::uint32_t>(prediction_count_);
  vision::AssociationCounters& counters = health_.association;
  const std::int32_t na =
      vision::associate(std::span<const vision::LandmarkPrediction>(vision_predictions_.data(),
                                                                    static_cast<std::size_t>(prediction_count_)),
                        features, config_.association, std::span(associations_), counters);
  match_count_ = 0;
  for (int a = 0; a < na; ++a) {
    const vision::Association& as = associations_[static_cast<std::size_t>(a)];
    if (as.feature < 0 || as.feature >= features.count || feature_used_[static_cast<std::size_t>(as.feature)]) continue;
    feature_used_[static_cast<std::size_t>(as.feature)] = true;
    matches_[static_cast<std::size_t>(match_count_++)] = Match{as.landmark, as.feature, false};
  }
  health_.associations += static_cast<std::uint64_t>(match_count_);
  health_.last_associations = static_cast<std::uint32_t>(match_count_);
  health_.last_inliers = 0;
  // Still lost: a handful of matches in gates that a drifted prediction has grown is more often wrong than right
  // (KITTI 07 after a second of black frames: 4 wrong matches pulled the pose 5 m away), so the gated matches
  // only count with at least lost_recover_min_matches of them.
  if (health_.lost && relocalised == RelocalisationOutcome::kFailed &&
      match_count_ < config_.lost_recover_min_matches) {
    health_.lost_matches_refused += static_cast<std::uint64_t>(match_count_);
    match_count_ = 0;
  }
  run_ransac();

  const std::uint32_t frame_before = estimator_.frame();
  int accepted_inliers = 0;
  int accepted_rescued = 0;
  const Status s1 = update_matches(true, features, accepted_inliers);
  const Status s2 = ok(s1) ? update_matches(false, features, accepted_rescued) : s1;
  remember_matched_descriptors(features, frame_before);
  const int accepted = accepted_inliers + accepted_rescued +
                       (relocalised == RelocalisationOutcome::kPoseUpdated
                            ? static_cast<int>(health_.last_relocalisation_inliers)
                            : 0);
  if (accepted > 0) last_vision_time_ = t;
  const bool reinitialise = update_lost_state(accepted, features.count);

  // Expected in view but not seen (or not accepted) this frame: a miss (spec §6.5 step 8).
  int nm = 0;
  const LandmarkTable& table = estimator_.landmarks();
  // Only a frame that tracked says a landmark is absent: a black or unmatched frame is no evidence.
  const int miss_scan = accepted >= config_.lost_min_matches ? table.size() : 0;
  for (int i = 0; i < miss_scan; ++i) {
    if (!in_view_[static_cast<std::size_t>(i)]) continue;
    const LandmarkEntry& e = table.at(i);
    if (e.last_hit_frame <= frame_before) missed_[static_cast<std::size_t>(nm++)] = e.id;
  }
  estimator_.mark_missed(std::span<const LandmarkId>(missed_.data(), static_cast<std::size_t>(nm)));
  if (reinitialise) {
    // The frame's features all become candidates of the new map (none of the old predictions stays in the way).
    clear_map();
    prediction_count_ = 0;
    in_view_.fill(false);
  }

  if (config_.tbi_frames > 0) track_candidates(features);
  create_landmarks(features);
  const Status s3 = estimator_.end_frame();
  prune_descriptor_tables();
  create_rigid_body();
  current_features_ = nullptr;
  if (!ok(s2)) return s2;
  return s3;
}

bool RoverSlam::update_lost_state(int accepted, int feature_count) noexcept {
  health_.last_accepted = static_cast<std::uint32_t>(accepted > 0 ? accepted : 0);
  const bool poor = accepted < config_.lost_min_matches;
  if (!poor) {
    health_.poor_frames = 0;
  } else if (health_.poor_frames < std::numeric_limits<std::uint32_t>::max()) {
    ++health_.poor_frames;
  }
  if (!health_.lost && health_.poor_frames >= static_cast<std::uint32_t>(config_.lost_after_frames)) {
    health_.lost = true;
    ++health_.lost_events;
    // The map it had when it got lost (ids ascend in creation order).
    lost_map_last_id_ = kInvalidLandmarkId;
    for (const LandmarkEntry& e : estimator_.landmarks().entries()) lost_map_last_id_ = std::max(lost_map_last_id_, e.id);
  } else if (health_.lost && !poor) {
    health_.lost = false;
    ++health_.recoveries;
  }
  if (health_.lost) ++health_.frames_lost;
  return health_.lost && poor && config_.lost_reinitialise && feature_count >= config_.lost_reinit_min_features;
}

RoverSlam::RelocalisationOutcome RoverSlam::relocalise(const vision::FeatureFrame& features) noexcept {
  ++health_.relocalisation_attempts;
  health_.last_relocalisation_points = 0;
  health_.last_relocalisation_matches = 0;
  health_.last_relocalisation_inliers = 0;
  // The map it had when it got lost, as 3-D points with descriptors.
  const EkfState& state = estimator_.state();
  int n = 0;
  const auto add = [&](const Eigen::Vector3d& p, const Eigen::Matrix3d& cov, const vision::Descriptor256& d,
                       LandmarkId id, int body_index) {
    if (n >= Relocaliser::kMaxMapPoints || !p.allFinite() || !cov.allFinite()) return;
    reloc_points_[static_cast<std::size_t>(n++)] = RelocalisationPoint{p, cov, d, id, body_index};
  };
  for (const LandmarkEntry& e : estimator_.landmarks().entries()) {
    if (e.id > lost_map_last_id_) continue;
    const int di = e.type == LandmarkType::kRigidBody ? -1 : point_descriptor_index(e.id);
    const vision::Descriptor256* d = di >= 0 ? &point_descriptors_[static_cast<std::size_t>(di)].recent : nullptr;
    if (e.type == LandmarkType::kXyz) {
      if (d != nullptr) add(state.segment<3>(e.offset), state.cov_block<3, 3>(e.offset, e.offset), *d, e.id, -1);
    } else if (e.type == LandmarkType::kInverseDepth) {
      const Vector6d x = state.segment<6>(e.offset);
      const double rho = x(inverse_depth::kInverseDistance);
      const int ir = e.offset + inverse_depth::kInverseDistance;
      // Only points whose depth is known: a point anywhere along its ray would mislead P3P.
      if (d == nullptr || !(rho > 0.0) || !(std::sqrt(state.cov(ir, ir)) <= config_.lost_reloc_max_depth_ratio * rho)) {
        continue;
      }
      const Matrix36d j = d_inverse_depth_point(x);
      add(inverse_depth_point(x), j * state.cov_block<6, 6>(e.offset, e.offset) * j.transpose(), *d, e.id, -1);
    } else {
      const BodyDescriptors* bd = body_descriptors(e.id);
      const RigidBodyShape* shape = estimator_.rigid_body_shape(e.id);
      if (bd == nullptr || shape == nullptr) continue;
      const PointQuaternion land = landmark_pose(state, e.offset);
      const Eigen::Matrix3d r = land.rotation();
      const Eigen::Matrix3d p_cov = state.cov_block<3, 3>(e.offset, e.offset);
      const int nb = std::min(shape->point_count, bd->count);
      for (int b = 0; b < nb; ++b) {
        const auto bi = static_cast<std::size_t>(b);
        add(land.transop(shape->body_points[bi]), p_cov + r * shape->body_point_covariances[bi] * r.transpose(),
            bd->recent[bi], e.id, b);
      }
    }
  }
  health_.last_relocalisation_points = static_cast<std::uint32_t>(n);
  const CameraRig& rig = estimator_.rig();
  RelocalisationResult found;
  const std::span<const RelocalisationPoint> points(reloc_points_.data(), static_cast<std::size_t>(n));
  if (!ok(relocaliser_.relocalise(points, features,
                                  std::span<const bool>(feature_used_.data(), static_cast<std::size_t>(features.count)),
                                  *rig.projection, config_.relocalisation, rng_, found))) {
    return RelocalisationOutcome::kFailed;
  }
  health_.last_relocalisation_matches = static_cast<std::uint32_t>(found.matches);
  health_.last_relocalisation_inliers = static_cast<std::uint32_t>(found.inliers);
  if (!found.found) return RelocalisationOutcome::kFailed;

  // Refinement: the inliers as the body points of one rigid body, the map, at identity (the virtual
  // observation's LM from the RANSAC pose, and its R from the pixel noise and the map points' covariances).
  // More inliers than a body holds: an even subsample over the (feature-ordered) inliers.
  const std::span<const RelocalisationMatch> matches = relocaliser_.matches();
  int inlier_total = 0;
  for (const RelocalisationMatch& m : matches) inlier_total += m.inlier ? 1 : 0;
  const int keep = std::min(inlier_total, kMaxBodyPoints);
  int no = 0;
  int seen = 0;
  for (const RelocalisationMatch& m : matches) {
    if (!m.inlier) continue;
    const int slot = static_cast<int>(static_cast<std::int64_t>(seen) * keep / inlier_total);
    ++seen;
    if (slot < no || no >= keep) continue;  // this slot is taken
    const vision::Feature& ft = features.features[static_cast<std::size_t>(m.feature)];
    Eigen::Vector3d ray;
    Eigen::Matrix<double, 3, 2> d_ray;
    if (!rig.projection->unproject(Eigen::Vector2d(ft.x, ft.y), ray, &d_ray) || !(ray.z() > 0.0)) continue;
    Eigen::Matrix<double, 2, 3> d_uv;
    d_uv << 1.0 / ray.z(), 0.0, -ray.x() / (ray.z() * ray.z()), 0.0, 1.0 / ray.z(), -ray.y() / (ray.z() * ray.z());
    const Eigen::Matrix2d j = d_uv * d_ray;
    const RelocalisationPoint& p = reloc_points_[static_cast<std::size_t>(m.point)];
    // The map point's uncertainty goes into the residual's weight (projected at the RANSAC pose), so the LM
    // leans on the well-known points; it is then not given again as a body-point covariance.
    const Eigen::Vector3d p_cam = found.eta_cam_map.transop(p.p_map);
    if (!(p_cam.z() > 0.0)) continue;
    Eigen::Matrix<double, 2, 3> d_proj;
    d_proj << 1.0 / p_cam.z(), 0.0, -p_cam.x() / (p_cam.z() * p_cam.z()), 0.0, 1.0 / p_cam.z(),
        -p_cam.y() / (p_cam.z() * p_cam.z());
    const Eigen::Matrix<double, 2, 3> d_map = d_proj * found.eta_cam_map.rotation();
    BodyPointObservation& o = reloc_observations_[static_cast<std::size_t>(no++)];
    o.body_point = p.p_map;
    o.body_point_covariance.setZero();
    o.uv = m.uv;
    o.uv_covariance = j * r_pixel_ * j.transpose() + d_map * p.covariance * d_map.transpose();
  }
  VirtualObservation vo;
  const std::uint64_t seed = (static_cast<std::uint64_t>(estimator_.frame()) << 32) ^ 0x5245'4c4fULL;
  if (!ok(compute_virtual_observation(std::span<const BodyPointObservation>(reloc_observations_.data(),
                                                                            static_cast<std::size_t>(no)),
                                      &found.eta_cam_map, nullptr, config_.virtual_observation, seed, vo))) {
    return RelocalisationOutcome::kFailed;
  }
  // The measurement is the robot pose in the map that this camera pose implies, not eta_cam_map itself: h is
  // then the robot pose block (H = I), linear in position, where eta_cam_map puts the map origin in the camera
  // and turns every heading error into a lever arm (a 23° kidnap left 0.2 m behind that way).
  const PointQuaternion map_cam = vo.eta_cam_land.inverse();
  const PointQuaternion cam_robot = rig.eta_robot_cam.inverse();
  VirtualObservation robot_obs = vo;
  robot_obs.eta_cam_land = compose(map_cam, cam_robot);
  const Matrix7d j = d_compose_d_left(map_cam, cam_robot) * d_inverse(vo.eta_cam_land);
  robot_obs.covariance = j * vo.covariance * j.transpose();
  RigidBodyExpectation expected;
  expected.eta_cam_land = estimator_.robot_pose();
  expected.d_robot_pose.setIdentity();
  MeasurementBlock& block = extra_blocks_[0];
  if (!ok(virtual_observation_block(robot_obs, expected, robot::kPosition, -1, kInvalidLandmarkId, config_.form,
                                    block))) {
    return RelocalisationOutcome::kFailed;
  }
  if (!pose_outside_gate(block)) {
    // The prediction holds: the map is where the gates are, and the usual association (with its point updates,
    // which keep the map's correlations) recovers. A pose measurement here would treat the map points' common
    // error as independent: on the synthetic drive it moved a 0.08-m prediction to 0.12 m.
    ++health_.relocalisations_confirmed;
    return RelocalisationOutcome::kPredictionConfirmed;
  }
  inflate_pose_covariance(robot_obs.eta_cam_land);
  UpdateResult result;
  if (!ok(estimator_.update({}, std::span<const MeasurementBlock>(&block, 1), &result))) {
    ++health_.update_failures;
    return RelocalisationOutcome::kFailed;
  }
  if (result.accepted == 0) {
    ++health_.relocalisations_gated;
    return RelocalisationOutcome::kFailed;
  }
  ++health_.relocalisations;
  for (const RelocalisationMatch& m : matches) {
    if (m.inlier) feature_used_[static_cast<std::size_t>(m.feature)] = true;
  }
  return RelocalisationOutcome::kPoseUpdated;
}

bool RoverSlam::pose_outside_gate(const MeasurementBlock& block) const noexcept {
  // The relocalised pose against the prediction's gate: NIS = νᵀ (H P Hᵀ + R)⁻¹ ν over the robot pose block.
  const int rows = block.dim;
  const Matrix7d p = estimator_.state().cov_block<7, 7>(robot::kPosition, robot::kPosition);
  Matrix7d s = Matrix7d::Identity();  // rows past `rows` stay identity (ν is 0 there)
  const Matrix7d h = block.h.block<7, 7>(0, 0);  // the block's only segment: the robot pose, columns 0-6
  const Matrix7d full = h * p * h.transpose() + block.r;
  s.topLeftCorner(rows, rows) = full.topLeftCorner(rows, rows);
  s.diagonal().head(rows).array() += block.s_regularization;
  Vector7d nu = Vector7d::Zero();
  nu.head(rows) = block.residual.head(rows);
  const Eigen::LDLT<Matrix7d> ldlt(s);
  const double nis = nu.dot(ldlt.solve(nu));
  const double gate = config_.estimator.update.chi2_gate[static_cast<std::size_t>(std::clamp(block.chi2_dof, 0, 7))];
  return !(ldlt.info() == Eigen::Success && std::isfinite(nis) && nis <= gate);
}

void RoverSlam::inflate_pose_covariance(const PointQuaternion& relocalised) noexcept {
  const Matrix7d p = estimator_.state().cov_block<7, 7>(robot::kPosition, robot::kPosition);
  // Outside the gate: the prediction was over-confident while lost (odometry that kept integrating a fault
  // through a blackout, a kidnapped rover). The gate is relaxed by growing the robot pose covariance to cover
  // the difference, one σ per axis: P_t += diag(Δt²), P_q += G diag(Δθ²) Gᵀ with G = ∂q/∂δθ (q = exp(δθ)·q̂).
  // Adding a positive semi-definite term keeps P valid; the relocalisation then sets the pose.
  const PointQuaternion robot = estimator_.robot_pose();
  const Eigen::Vector3d dt = relocalised.t - robot.t;
  Eigen::Vector4d dq = quat_multiply(quat_normalized(relocalised.q), quat_inverse(robot.q));
  if (dq[0] < 0.0) dq = -dq;
  const Eigen::Vector3d dtheta = 2.0 * dq.tail<3>();
  constexpr double kMinPositionVariance = 1e-4;  // m², (1 cm)²
  constexpr double kMinAttitudeVariance = 1e-6;  // rad², (1 mrad)²
  const Eigen::Vector3d var_t = dt.cwiseProduct(dt).array() + kMinPositionVariance;
  const Eigen::Vector3d var_theta = dtheta.cwiseProduct(dtheta).array() + kMinAttitudeVariance;
  const Eigen::Matrix<double, 4, 3> g = 0.5 * quat_right_matrix(robot.q).rightCols<3>();
  const Eigen::Matrix4d add_q = g * var_theta.asDiagonal() * g.transpose();
  EkfState& m = estimator_.mutable_state();
  for (int i = 0; i < 3; ++i) m.set_cov(robot::kPosition + i, robot::kPosition + i, p(i, i) + var_t[i]);
  for (int i = 0; i < 4; ++i) {
    for (int j = 0; j <= i; ++j) {
      m.set_cov(robot::kQuaternion + i, robot::kQuaternion + j, p(3 + i, 3 + j) + add_q(i, j));
    }
  }
}

Status RoverSlam::restart(const double* robot_x, const ConstMatrixView& robot_p) noexcept {
  const Status s = estimator_.restart(robot_x, robot_p);
  prune_descriptor_tables();
  return s;
}

void RoverSlam::clear_map() noexcept {
  // From the back: removing the last landmark moves no other block of the state.
  for (int guard = 0; guard < kMaxLandmarks && estimator_.landmarks().size() > 0; ++guard) {
    const LandmarkTable& table = estimator_.landmarks();
    if (!ok(estimator_.remove_landmark(table.at(table.size() - 1).id))) break;
  }
  prune_descriptor_tables();
  ++health_.map_reinitialisations;
}

RoverPoseEstimate RoverSlam::estimate() const noexcept {
  RoverPoseEstimate out;
  out.time = last_time_;
  if (!initialised_) return out;
  const EkfState& state = estimator_.state();
  PointQuaternion pose = estimator_.robot_pose();
  const double qn = pose.q.norm();
  if (qn > 0.0) pose.q /= qn;
  out.eta_map_body = pose;
  out.velocity_map = state.segment<3>(robot::kVelocity);
  // Map-frame attitude error: q = quat_exp(δθ)·q̂ ⇒ δθ ≈ 2 vec(δq · q̂*), δq the error of the (unit) 4-vector.
  Eigen::Matrix<double, 6, 7> j = Eigen::Matrix<double, 6, 7>::Zero();
  j.topLeftCorner<3, 3>().setIdentity();
  j.bottomRightCorner<3, 4>() = 2.0 * quat_right_matrix(quat_conjugate(pose.q)).bottomRows<3>() / (qn > 0.0 ? qn : 1.0);
  const Matrix7d p = state.cov_block<7, 7>(0, 0);
  out.covariance = j * p * j.transpose();
  out.tracking = last_vision_time_.valid() && last_time_.valid() &&
                 (last_time_ - last_vision_time_).seconds_f() <= config_.tracking_timeout_s;
  return out;
}

}  // namespace cairn::slam
