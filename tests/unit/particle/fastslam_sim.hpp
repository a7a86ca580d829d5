#pragma once
// Drives the particle filter (FastSLAM 2.0, or the RBPF of rbpf.hpp) through the planar-SLAM scene of
// tests/unit/range_bearing (a circle among 12 landmarks, noise drawn from the filter's own models) and scores it
// against the truth and against dead reckoning. `SceneDescriptors` gives the scene's landmarks an appearance.
#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <random>

#include "../range_bearing/planar_sim.hpp"
#include "cairn/particle/fastslam2.hpp"

namespace cairn::test {

// A unit-norm descriptor per landmark; each view adds Gaussian noise per element and renormalises. The default
// noise gives squared distances of about 0.05 between two views of one landmark, as seed 004 measured for
// consecutive SIFT views (digest §4.3); independent random landmarks are about 2 apart.
struct SceneDescriptors {
  static constexpr int kDim = 16;
  using Descriptor = std::array<float, kDim>;
  double sigma = 0.04;
  std::array<Descriptor, PlanarSim::kLandmarks> base{};
  std::mt19937 rng;

  static void normalise(Descriptor& d) {
    double n = 0.0;
    for (const float v : d) n += static_cast<double>(v) * v;
    for (float& v : d) v = static_cast<float>(v / std::sqrt(n));
  }
  explicit SceneDescriptors(unsigned seed) : rng(seed) {
    std::normal_distribution<double> n(0.0, 1.0);
    for (Descriptor& d : base) {
      for (float& v : d) v = static_cast<float>(n(rng));
      normalise(d);
    }
  }
  Descriptor view(int landmark) {
    std::normal_distribution<double> n(0.0, sigma);
    Descriptor d = base[static_cast<std::size_t>(landmark)];
    for (float& v : d) v = static_cast<float>(v + n(rng));
    normalise(d);
    return d;
  }
};

// The filter's configuration for the scene: capacities for its 12 landmarks, its sensor and perceptual range.
inline particle::FastSlamConfig scene_config(const PlanarSim& sim, int particles, std::uint64_t seed) {
  particle::FastSlamConfig c;
  c.particles = particles;
  c.landmark_capacity = 32;
  c.candidate_capacity = 16;
  c.sensor = sim.sensor;
  c.seed = seed;
  c.visible_max_range = sim.max_range;
  c.visible_half_angle = 3.2;  // the scene's sensor sees all round
  return c;
}

struct FastSlamRunScore {
  double position_rms = 0.0;     // weighted mean pose vs truth, over the steps
  double dead_reckoning_rms = 0.0;
  double final_error = 0.0;
  double mean_effective_fraction = 0.0;  // N_eff / M after each scan, averaged
  int steps = 0;
};

// `keyed`: detections carry their landmark's index + 1 (known association), else none (maximum likelihood).
// With `descriptors`, every detection carries a view of its landmark's descriptor.
inline FastSlamRunScore run_fastslam(PlanarSim& sim, particle::FastSlam2& filter, int steps, bool keyed,
                                     SceneDescriptors* descriptors = nullptr) {
  using namespace cairn::estimation;
  const UnicycleMotionModel model(sim.noise);
  std::array<std::pair<int, RangeBearing>, PlanarSim::kLandmarks> seen{};
  std::array<particle::Observation, PlanarSim::kLandmarks> scan{};
  std::array<SceneDescriptors::Descriptor, PlanarSim::kLandmarks> views{};
  Eigen::Matrix<double, 7, 1> dr = sim.truth;
  FastSlamRunScore s;
  double sum2 = 0.0, dr2 = 0.0, neff = 0.0;
  for (int k = 0; k < steps; ++k) {
    const MotionInput u = sim.step();
    if (!ok(filter.predict(model, u, sim.dt))) return s;
    dr = planar_propagate(dr, u.u[0], u.u[1], 0.0, sim.dt);
    const int n = sim.observe(seen);
    for (int i = 0; i < n; ++i) {
      particle::Observation& o = scan[static_cast<std::size_t>(i)];
      o.z = seen[static_cast<std::size_t>(i)].second;
      o.r = sim.r();
      o.key = keyed ? seen[static_cast<std::size_t>(i)].first + 1 : 0;
      if (descriptors != nullptr) {
        views[static_cast<std::size_t>(i)] = descriptors->view(seen[static_cast<std::size_t>(i)].first);
        o.descriptor = std::span<const float>(views[static_cast<std::size_t>(i)]);
      }
    }
    if (!ok(filter.update(std::span<const particle::Observation>(scan.data(), static_cast<std::size_t>(n))))) return s;
    neff += filter.effective_sample_size() / filter.particle_count();
    const particle::PoseVector m = filter.mean_pose();
    const Eigen::Vector2d e = m.head<2>() - sim.truth.head<2>();
    sum2 += e.squaredNorm();
    dr2 += (dr.head<2>() - sim.truth.head<2>()).squaredNorm();
    if (std::getenv("CAIRN_FASTSLAM_TRACE") != nullptr && k % 30 == 0) {
      std::printf("  step %d error %.3f m, dead reckoning %.3f m, N_eff %.1f\n", k, e.norm(),
                  (dr.head<2>() - sim.truth.head<2>()).norm(), filter.effective_sample_size());
    }
    s.final_error = e.norm();
  }
  s.steps = steps;
  s.position_rms = std::sqrt(sum2 / steps);
  s.dead_reckoning_rms = std::sqrt(dr2 / steps);
  s.mean_effective_fraction = neff / steps;
  return s;
}

}  // namespace cairn::test
