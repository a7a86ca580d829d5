#pragma once
// Shared run loop of the RoverSlam tests: drives a RoverSlam through a synthetic World (CAN-rate predictions,
// camera frames every can_per_frame samples) and measures the position error against the truth.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <memory>

#include "cairn/slam/rover_slam.hpp"
#include "synthetic_world.hpp"

namespace cairn::test {

inline slam::RoverSlamConfig rover_slam_test_config() {
  slam::RoverSlamConfig c;
  c.estimator.capacity = 1024;
  c.estimator.rho0 = 0.2;
  c.estimator.sigma_rho = 0.2;
  c.estimator.confirm_hits = 3;
  c.estimator.delete_after_misses = 10;
  c.estimator.x0 = {0, 0, 0, 1, 0, 0, 0};
  c.estimator.p0_diag = {};
  // The gyro bias is unknown at the start (the world's is 3 mrad/s): σ 5 mrad/s.
  for (int i = 13; i < 16; ++i) c.estimator.p0_diag[static_cast<std::size_t>(i)] = 2.5e-5;
  // The world's slip episodes (+10% for 5 s) are a correlated error the white speed noise must cover.
  c.noise.speed_sigma = 0.2;
  c.noise.lateral_sigma = 0.01;
  c.pixel_sigma = 1.0;
  return c;
}

struct RunResult {
  double ate_rmse = 0.0;    // position RMSE over the frames (no alignment: the start pose is the gauge)
  double final_error = 0.0;
  double path_length = 0.0;
  double mean_frame_ms = 0.0;
  double max_frame_ms = 0.0;
  int frames = 0;
  double nees_sum = 0.0;    // 6-dof pose NEES summed over the sampled frames
  int nees_count = 0;
};

// Map-frame attitude error of `est` against `truth`: q_truth = quat_exp(δθ)·q_est.
inline Eigen::Vector3d attitude_error(const Eigen::Vector4d& q_est, const Eigen::Vector4d& q_truth) {
  Eigen::Vector4d d = quat_multiply(q_truth, quat_conjugate(q_est));
  if (d[0] < 0) d = -d;
  return 2.0 * d.tail<3>();
}

// Runs steps [0, steps) (all when steps < 0). NEES every nees_every frames (0: never).
inline RunResult run_world(World& world, slam::RoverSlam& slam, vision::FeatureFrame& frame, int steps = -1,
                           int nees_every = 0) {
  RunResult r;
  const int n = steps < 0 ? world.steps() + 1 : std::min(steps, world.steps() + 1);
  double se = 0.0;
  double total_ms = 0.0;
  for (int k = 0; k < n; ++k) {
    (void)slam.predict_to(world.time(k), world.input(k));
    if (!world.is_frame(k)) continue;
    world.observe(k, frame);
    const auto t0 = std::chrono::steady_clock::now();
    (void)slam.process_frame(world.time(k), frame);
    const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    total_ms += ms;
    if (std::getenv("CAIRN_SLAM_SLOW") != nullptr && ms > std::atof(std::getenv("CAIRN_SLAM_SLOW"))) {
      const auto& h = slam.health();
      std::printf("slow frame %d: %.1f ms, dim %d, in_view %u, assoc %u, RB %d, RB created %llu, VO %llu, evicted %llu\n",
                  r.frames, ms, slam.estimator().state().dim(), h.last_in_view, h.last_associations,
                  slam.estimator().health().landmarks_by_type[2], (unsigned long long)h.rigid_bodies_created,
                  (unsigned long long)h.virtual_observations, (unsigned long long)h.evicted);
    }
    r.max_frame_ms = std::max(r.max_frame_ms, ms);
    const slam::RoverPoseEstimate e = slam.estimate();
    const Eigen::Vector3d dp = e.eta_map_body.t - world.pose(k).t;
    se += dp.squaredNorm();
    r.final_error = dp.norm();
    ++r.frames;
    if (std::getenv("CAIRN_SLAM_TRACE") != nullptr && r.frames % 10 == 0) {
      const auto& h = slam.health();
      const auto& eh = slam.estimator().health();
      std::printf("f %4d t %6.1f err %.3f in_view %3u assoc %3u inl %3u lm %3d dim %4d ID %d XYZ %d RB %d gated %llu | nf %d empty %llu amb %llu | rbc %u clusters %llu rej %llu vi %.3g\n",
                  r.frames, world.time(k).seconds_f(), dp.norm(), h.last_in_view, h.last_associations, h.last_inliers,
                  slam.estimator().landmarks().size(), slam.estimator().state().dim(), eh.landmarks_by_type[0],
                  eh.landmarks_by_type[1], eh.landmarks_by_type[2], (unsigned long long)h.gated, frame.count,
                  (unsigned long long)h.association.empty_gates, (unsigned long long)h.association.ambiguous,
                  h.last_rigid_body_candidates, (unsigned long long)h.rigid_body_clusters,
                  (unsigned long long)h.rigid_body_rejected, h.last_rigid_body_var_index);
    }
    if (nees_every > 0 && r.frames % nees_every == 0) {
      Eigen::Matrix<double, 6, 1> err;
      err << -dp, attitude_error(e.eta_map_body.q, world.pose(k).q);
      r.nees_sum += err.dot(e.covariance.ldlt().solve(err));
      ++r.nees_count;
    }
  }
  r.ate_rmse = r.frames > 0 ? std::sqrt(se / r.frames) : 0.0;
  r.mean_frame_ms = r.frames > 0 ? total_ms / r.frames : 0.0;
  double s = 0;
  for (int k = 1; k < n; ++k) s += (world.pose(k).t - world.pose(k - 1).t).norm();
  r.path_length = s;
  return r;
}

}  // namespace cairn::test
