#pragma once
// The small fixtures of the particle-filter unit tests: a detection with a diagonal R, the small configuration
// (16 landmarks, 8 candidates, seed 11) and a unicycle standing still.
#include <cstdint>

#include "cairn/estimation/planar_motion_model.hpp"
#include "cairn/particle/fastslam2.hpp"

namespace cairn::particle::test_util {

inline constexpr double kSigmaR = 0.1, kSigmaB = 0.02;

inline Observation obs(double range, double bearing, std::int64_t key, double sr = kSigmaR, double sb = kSigmaB) {
  Observation o;
  o.z.range = range;
  o.z.bearing = bearing;
  o.key = key;
  o.r = Eigen::Vector3d(sr * sr, sb * sb, sb * sb).asDiagonal();
  return o;
}

inline FastSlamConfig small_config(int particles) {
  FastSlamConfig c;
  c.particles = particles;
  c.landmark_capacity = 16;
  c.candidate_capacity = 8;
  c.seed = 11;
  return c;
}

// A unicycle standing still (v = ω = 0) diffuses by exactly diag(σ_v², σ_lat², σ_ω²) Δt at ψ = 0.
inline estimation::UnicycleMotionModel still_model(double sx, double sy, double spsi) {
  estimation::PlanarNoise n;
  n.speed_sigma = sx;
  n.speed_sigma_per_mps = 0.0;
  n.lateral_sigma = sy;
  n.yaw_rate_sigma = spsi;
  n.yaw_rate_sigma_per_radps = 0.0;
  n.yaw_rate_sigma_per_mps = 0.0;
  return estimation::UnicycleMotionModel(n);
}

}  // namespace cairn::particle::test_util
