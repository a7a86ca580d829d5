#include "cairn/sim/paper_study.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <memory>
#include <unordered_map>

#include "cairn/estimation/constant_velocity_model.hpp"
#include "cairn/estimation/estimator.hpp"
#include "cairn/estimation/rigid_body_lifecycle.hpp"
#include "cairn/eval/alignment.hpp"

namespace cairn::sim {
namespace est = cairn::estimation;

PaperTest paper_test(int number) {
  PaperTest t;
  t.number = number;
  t.rigid_bodies = number == 2 || number == 3 || number == 5 || number == 6;
  t.max_body_point_split = number == 3 || number == 6;
  t.constrain_to = number >= 4 ? 4 : 0;
  t.constrain_rigid_only = number == 5 || number == 6;
  return t;
}

PaperProcessNoise paper_process_noise(PaperPath path) noexcept {
  return path == PaperPath::kUShaped ? PaperProcessNoise{30.0, 1.0} : PaperProcessNoise{15.0, 0.5};
}

namespace {

est::Descriptor to_descriptor(const Descriptor& d, int feature) {
  est::Descriptor out;
  out.feature_id = static_cast<std::uint32_t>(feature + 1);  // 0 means "unknown"
  out.length = static_cast<std::uint16_t>(std::min<int>(kDescriptorDim, est::kDescriptorDim));
  for (int i = 0; i < out.length; ++i) out.values[static_cast<std::size_t>(i)] = d[static_cast<std::size_t>(i)];
  return out;
}

double descriptor_distance2(const est::Descriptor& a, const Descriptor& b) {
  double s = 0.0;
  for (int i = 0; i < a.length; ++i) {
    const double d = static_cast<double>(a.values[static_cast<std::size_t>(i)]) - b[static_cast<std::size_t>(i)];
    s += d * d;
  }
  return s;
}

// Mean Euclidean distance after the least-squares similarity alignment (spec §7.1, §9.16).
double aligned_mean_error(const std::vector<Eigen::Vector3d>& estimate, const std::vector<Eigen::Vector3d>& truth,
                          double& scale) {
  const auto n = static_cast<Eigen::Index>(estimate.size());
  Eigen::Matrix3Xd src(3, n), dst(3, n);
  for (Eigen::Index i = 0; i < n; ++i) {
    src.col(i) = estimate[static_cast<std::size_t>(i)];
    dst.col(i) = truth[static_cast<std::size_t>(i)];
  }
  const auto s = eval::umeyama(src, dst, eval::AlignMode::kSim3);
  scale = s.scale;
  double sum = 0.0;
  for (Eigen::Index i = 0; i < n; ++i) sum += (s.apply(src.col(i)) - dst.col(i)).norm();
  return n > 0 ? sum / static_cast<double>(n) : 0.0;
}

}  // namespace

PaperRunResult run_paper(PaperPath path, int test_number, std::uint64_t seed, const PaperRunOptions& options) {
  const auto wall_start = std::chrono::steady_clock::now();
  const PaperTest test = paper_test(test_number);
  const PaperScene scene(path, options.scene, options.camera, seed);
  const PaperCamera& cam = options.camera;
  std::mt19937_64 noise_rng(seed * 7919ULL + 17ULL);
  std::mt19937_64 choice_rng(seed * 104729ULL + 3ULL);

  PaperRunResult result;
  result.path = path;
  result.test = test_number;
  result.seed = seed;

  est::PinholeParameters pinhole;
  pinhole.fx = pinhole.fy = cam.focal_px;
  pinhole.cx = cam.cx;
  pinhole.cy = cam.cy;
  // min_depth stays at its default: the inverse-depth model checks the ρ-scaled ray, whose depth is about 1.
  const est::PinholeProjection projection(pinhole);
  est::CameraRig rig;
  rig.projection = &projection;

  // Gauge and scale (spec §9.17): the first pose is the ground truth with near-zero covariance; the velocity
  // starts at the truth with a moderate covariance, so that the scene's scale is the truth's.
  est::EstimatorConfig config;
  config.capacity = est::robot::kCameraDim + 6 * (options.max_landmarks + options.fusion_window);
  config.robot_dim = est::robot::kCameraDim;
  const PointQuaternion start = scene.true_pose(0);
  const Eigen::Vector3d v0 = scene.spline().velocity(0.0);
  for (int i = 0; i < 3; ++i) {
    config.x0[static_cast<std::size_t>(est::robot::kPosition + i)] = start.t[i];
    config.x0[static_cast<std::size_t>(est::robot::kVelocity + i)] = v0[i];
    config.p0_diag[static_cast<std::size_t>(est::robot::kPosition + i)] = 1e-10;
    config.p0_diag[static_cast<std::size_t>(est::robot::kVelocity + i)] = 25.0;
    config.p0_diag[static_cast<std::size_t>(est::robot::kAngularVelocity + i)] = 1.0;
  }
  if (options.initial_omega_from_truth) {
    // World-frame rate (the model multiplies on the left): q(h) q(0)^-1 = quat(ω h).
    const double h = 1e-4;
    const Eigen::Vector4d dq = quat_multiply(scene.spline().pose(h).q, quat_inverse(start.q));
    const Eigen::Vector3d w0 = 2.0 * (dq[0] < 0 ? -1.0 : 1.0) * dq.tail<3>() / h;
    for (int i = 0; i < 3; ++i) config.x0[static_cast<std::size_t>(est::robot::kAngularVelocity + i)] = w0[i];
  }
  for (int i = 0; i < 4; ++i) {
    config.x0[static_cast<std::size_t>(est::robot::kQuaternion + i)] = start.q[i];
    config.p0_diag[static_cast<std::size_t>(est::robot::kQuaternion + i)] = 1e-10;
  }
  if (!options.descriptor_matching && !options.gate_oracle) config.update.chi2_gate.fill(1e30);
  config.max_landmarks = options.max_landmarks;
  config.remove_mirrored = options.remove_mirrored;
  config.update_iterations = options.update_iterations;
  config.release_sigma_ratio = options.release_sigma_ratio;
  config.rho0 = 1.0 / options.initial_depth;
  config.sigma_rho = options.sigma_rho_ratio / options.initial_depth;
  est::ConstantVelocityConfig cv;
  const PaperProcessNoise noise = paper_process_noise(path);
  cv.sigma_v = options.sigma_v > 0.0 ? options.sigma_v : noise.sigma_v;
  cv.sigma_omega = options.sigma_omega > 0.0 ? options.sigma_omega : noise.sigma_omega;
  const est::ConstantVelocityModel motion(cv);

  auto estimator = std::make_unique<est::Estimator>();
  if (!ok(estimator->init(config, rig))) {
    result.failed = true;
    return result;
  }

  est::RigidBodyLifecycleConfig fusion_config;
  fusion_config.generation.window = options.fusion_window;
  fusion_config.generation.threshold = options.fusion_threshold;
  fusion_config.generation.normalised = true;
  fusion_config.fusion.split = test.max_body_point_split ? est::CovarianceSplit::kMaxBodyPointCovariance
                                                         : est::CovarianceSplit::kMaxPoseCovariance;
  est::VirtualObservationConfig vo_config;
  vo_config.persistent_body_points = options.persistent_body_points;
  auto fusion_workspace = std::make_unique<est::RigidBodyLifecycleWorkspace>();
  std::vector<est::BodyPointMatch> body_matches;
  std::vector<est::MeasurementBlock> blocks(est::kMaxBodyPoints);
  std::vector<est::MeasurementBlock> extra;
  std::vector<est::LandmarkId> rigid_ids;

  const Eigen::Matrix2d r_pixel = Eigen::Matrix2d::Identity() * cam.pixel_sigma * cam.pixel_sigma;
  const double dt = 1.0 / cam.fps;
  std::vector<Observation> observations;
  std::vector<int> observed_index(static_cast<std::size_t>(options.scene.features), -1);
  std::vector<est::PointObservation> points;
  std::vector<est::LandmarkId> missed;
  std::vector<bool> feature_in_map(static_cast<std::size_t>(options.scene.features), false);
  std::vector<int> candidates;
  std::vector<Eigen::Vector2d> occupied;  // image positions of the landmarks predicted in view this frame

  for (int frame = 0; frame < options.scene.frames; ++frame) {
    if (frame > 0 && !ok(estimator->predict(motion, est::MotionInput{}, dt))) break;
    scene.observe(frame, noise_rng, observations);
    std::fill(observed_index.begin(), observed_index.end(), -1);
    for (std::size_t i = 0; i < observations.size(); ++i) {
      observed_index[static_cast<std::size_t>(observations[i].feature)] = static_cast<int>(i);
    }

    // Association: each landmark predicted inside the image is matched to its feature (by identity, or by the
    // nearest descriptor inside a 3-sigma window), or counted as missed.
    points.clear();
    missed.clear();
    occupied.clear();
    std::fill(feature_in_map.begin(), feature_in_map.end(), false);
    extra.clear();
    rigid_ids.clear();
    for (const est::LandmarkEntry& lm : estimator->landmarks().entries()) {
      if (lm.type == est::LandmarkType::kRigidBody) {
        rigid_ids.push_back(lm.id);
        continue;
      }
      const int feature = static_cast<int>(lm.descriptor.feature_id) - 1;
      if (feature >= 0) feature_in_map[static_cast<std::size_t>(feature)] = true;
      Eigen::Vector2d z;
      Eigen::Matrix2d s;
      if (!ok(estimator->predict_point(lm.id, r_pixel, z, s))) continue;
      if (z.x() < 0 || z.y() < 0 || z.x() >= cam.width || z.y() >= cam.height) continue;
      occupied.push_back(z);
      int match = -1;
      if (!options.descriptor_matching) {
        match = feature >= 0 ? observed_index[static_cast<std::size_t>(feature)] : -1;
      } else {
        const Eigen::Matrix2d s_inv = s.inverse();
        double best = std::numeric_limits<double>::infinity(), second = best;
        for (std::size_t i = 0; i < observations.size(); ++i) {
          const Eigen::Vector2d nu = observations[i].pixel - z;
          if (nu.dot(s_inv * nu) > 11.83) continue;  // 3 sigma in 2-D
          const double d = descriptor_distance2(lm.descriptor, observations[i].descriptor);
          if (d < best) { second = best; best = d; match = static_cast<int>(i); }
          else if (d < second) { second = d; }
        }
        if (match >= 0 && best > options.descriptor_ratio * options.descriptor_ratio * second) match = -1;
      }
      if (match < 0) {
        missed.push_back(lm.id);
        continue;
      }
      est::PointObservation o;
      o.id = lm.id;
      o.z = observations[static_cast<std::size_t>(match)].pixel;
      o.r = r_pixel;
      points.push_back(o);
    }
    // Rigid bodies: their body points carry the features they were made of (spec §6.5 step 4).
    for (const est::LandmarkId id : rigid_ids) {
      const est::RigidBodyShape* shape = estimator->rigid_body_shape(id);
      if (shape == nullptr) continue;
      body_matches.clear();
      for (int i = 0; i < shape->point_count; ++i) {
        const int feature = static_cast<int>(shape->descriptors[static_cast<std::size_t>(i)].feature_id) - 1;
        if (feature < 0) continue;
        feature_in_map[static_cast<std::size_t>(feature)] = true;
        const int match = observed_index[static_cast<std::size_t>(feature)];
        if (match >= 0) {
          body_matches.push_back({i, observations[static_cast<std::size_t>(match)].pixel});
          occupied.push_back(observations[static_cast<std::size_t>(match)].pixel);
        }
      }
      if (body_matches.empty()) continue;
      est::RigidBodyMeasurementResult rb_result;
      if (ok(est::rigid_body_observation_blocks(*estimator, id, body_matches, r_pixel, vo_config,
                                                est::VirtualObservationForm::kLocal6, blocks, rb_result))) {
        for (int b = 0; b < rb_result.blocks; ++b) extra.push_back(blocks[static_cast<std::size_t>(b)]);
      }
    }
    est::UpdateResult update_result;
    if (!ok(estimator->update(points, extra, &update_result))) break;
    result.mean_matched += update_result.accepted;
    result.mean_visible += static_cast<double>(observations.size());
    result.mean_landmarks += estimator->landmarks().size();
    estimator->mark_missed(missed);

    // New inverse-depth landmarks from features not yet in the map (undelayed initialisation, spec §6.3).
    if (estimator->creation_enabled()) {
      candidates.clear();
      for (const auto& o : observations) {
        if (!feature_in_map[static_cast<std::size_t>(o.feature)] && o.pixel.x() >= 0 && o.pixel.y() >= 0 &&
            o.pixel.x() < cam.width && o.pixel.y() < cam.height) {
          candidates.push_back(static_cast<int>(&o - observations.data()));
        }
      }
      std::shuffle(candidates.begin(), candidates.end(), choice_rng);
      int created = 0;
      while (created < options.max_new_per_frame && estimator->landmarks().size() < options.max_landmarks &&
             !candidates.empty()) {
        // Spec §6.5 step 7: new landmarks come from features far in the image from every landmark projection.
        // Greedy farthest point: the candidate whose nearest occupied position is farthest, if far enough.
        std::size_t best = 0;
        double best_d2 = -1.0;
        for (std::size_t k = 0; k < candidates.size(); ++k) {
          const Eigen::Vector2d& px = observations[static_cast<std::size_t>(candidates[k])].pixel;
          double d2 = std::numeric_limits<double>::infinity();
          for (const auto& q : occupied) d2 = std::min(d2, (px - q).squaredNorm());
          if (d2 > best_d2) { best_d2 = d2; best = k; }
        }
        if (best_d2 < options.min_separation_px * options.min_separation_px) break;
        const int c = candidates[best];
        candidates[best] = candidates.back();
        candidates.pop_back();
        const Observation& o = observations[static_cast<std::size_t>(c)];
        occupied.push_back(o.pixel);
        if (options.known_map_sigma > 0.0) {
          std::normal_distribution<double> nd(0.0, options.known_map_sigma);
          const Eigen::Vector3d p = scene.features()[static_cast<std::size_t>(o.feature)].position_world +
                                    Eigen::Vector3d(nd(choice_rng), nd(choice_rng), nd(choice_rng));
          if (estimator->add_xyz_landmark(p, Eigen::Matrix3d::Identity() * options.known_map_sigma * options.known_map_sigma,
                                          to_descriptor(o.descriptor, o.feature)).ok()) {
            ++created;
          }
        } else if (estimator->add_inverse_depth_landmark(o.pixel, r_pixel, to_descriptor(o.descriptor, o.feature)).ok()) {
          ++created;
        }
      }
    }
    if (!ok(estimator->end_frame())) break;
    if (options.project_rho_fraction > 0.0) {
      const double rho_min = options.project_rho_fraction / options.initial_depth;
      est::EkfState& st = estimator->mutable_state();
      for (int i = 0; i < estimator->landmarks().size(); ++i) {
        const est::LandmarkEntry& lm = estimator->landmarks().at(i);
        if (lm.type != est::LandmarkType::kInverseDepth) continue;
        const int rho = lm.offset + est::inverse_depth::kInverseDistance;
        const double r = st.mean_data()[rho];
        const double v = st.cov(rho, rho);
        if (r >= rho_min || !(v > 0.0)) continue;
        const double g = (rho_min - r) / v;
        for (int k = 0; k < st.dim(); ++k) st.mean_data()[k] += st.cov(k, rho) * g;
        ++result.rho_projections;
      }
    }
    if (options.delete_behind_sigma > 0.0) {
      // An inverse-depth landmark confidently beyond infinity (ρ + kσ_ρ < 0) describes no point in front of its
      // anchor: the filter has absorbed it into a wrong configuration, and keeping it pulls the map that way.
      for (int i = estimator->landmarks().size() - 1; i >= 0; --i) {
        const est::LandmarkEntry& lm = estimator->landmarks().at(i);
        if (lm.type != est::LandmarkType::kInverseDepth) continue;
        const int rho = lm.offset + est::inverse_depth::kInverseDistance;
        const double r = estimator->state().mean_data()[rho];
        if (r + options.delete_behind_sigma * std::sqrt(estimator->state().cov(rho, rho)) < 0.0) {
          (void)estimator->remove_landmark(lm.id);
          ++result.deleted_behind;
        }
      }
    }
    if (test.rigid_bodies && estimator->creation_enabled()) {
      (void)est::create_rigid_body_if_rigid(*estimator, fusion_config, *fusion_workspace);
    }
    if (test.constrain_to > 0 && frame + 1 == options.constrain_frame) {
      (void)estimator->constrain_landmarks(test.constrain_to, test.constrain_rigid_only
                                                                  ? est::ConstrainPolicy::kRigidBodiesOnly
                                                                  : est::ConstrainPolicy::kAnyType);
    }
    result.max_landmarks_seen = std::max(result.max_landmarks_seen, estimator->landmarks().size());
    result.estimate.push_back(estimator->robot_pose().t);
    result.truth.push_back(scene.true_pose(frame).t);
    result.frames = frame + 1;
  }

  const auto& health = estimator->health();
  result.rigid_bodies_created = static_cast<int>(health.rigid_bodies_created);
  result.updates_gated = health.gated;
  result.faults = health.faults;
  if (result.frames > 0) {
    result.mean_matched /= result.frames;
    result.mean_visible /= result.frames;
    result.mean_landmarks /= result.frames;
  }
  for (const est::LandmarkEntry& lm : estimator->landmarks().entries()) {
    if (lm.type != est::LandmarkType::kInverseDepth) continue;
    ++result.final_inverse_depth;
    if (!(estimator->state().mean_data()[lm.offset + est::inverse_depth::kInverseDistance] > 0.0)) ++result.final_negative_rho;
  }
  result.id_to_xyz = health.id_to_xyz;
  result.covariance_repairs = health.covariance_repairs;
  result.mirrored_max = health.mirrored_max;
  result.mirrored_frames = health.mirrored_frames;
  result.mirrored_removed = health.mirrored_removed;
  result.covariance_min_pivot = health.covariance_min_pivot;
  result.deleted = health.deleted;
  result.nis_mean = health.nis_mean;
  result.mean_error = aligned_mean_error(result.estimate, result.truth, result.scale);
  // A run that diverged is a failure even when its aligned error is below 60: a far runaway drives the fitted
  // scale to ~0, which maps the whole estimate onto the truth's centroid and scores the truth's own spread
  // (55.5 on the U path). A safe-state reset (fault) means the filter lost its map.
  result.failed = result.frames < options.scene.frames || !std::isfinite(result.mean_error) ||
                  result.mean_error > options.failure_error || !(result.scale > options.min_alignment_scale) ||
                  result.faults > 0;
  result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_start).count();
  return result;
}

}  // namespace cairn::sim
