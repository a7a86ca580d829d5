#pragma once
// A feature-level synthetic Mars yard for RoverSlam: flat textured ground (3-D points with unique binary
// descriptors) and rocks (clusters of points on hemispheres), a rover driving an S-shaped arc with wheel
// odometry (scale error, slip episodes) and a 3-axis gyro (bias, white noise), and a camera that projects the
// points through a vision lens model with pixel noise, flipped descriptor bits and clutter features.
// Everything is allocated in the constructor; observe() and the input accessors do not touch the heap.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <random>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "cairn/core/point_quaternion.hpp"
#include "cairn/estimation/rover_motion_model.hpp"
#include "cairn/vision/feature_extractor.hpp"
#include "cairn/vision/lens_models.hpp"

namespace cairn::test {

struct WorldConfig {
  std::uint64_t seed = 1;
  double duration_s = 120.0;
  double can_rate_hz = 50.0;
  int can_per_frame = 5;            // camera at can_rate / can_per_frame
  double speed = 0.5;               // m/s
  double ground_density = 0.8;      // points per m²
  double rock_spacing_m = 3.0;      // one rock per this much path, on either side
  int rock_points = 40;
  double pixel_sigma = 0.7;
  int clutter = 20;                 // random features per frame (outliers)
  int max_descriptor_flips = 12;
  // Odometry errors.
  double wheel_scale_error = 0.01;   // mean slip: wheels over-report by this fraction (as cairn-sim rover)
  double slip_variation = 0.006;     // slow variation of the slip about its mean (amplitude, 30 s period)
  double slip_extra = 0.10;         // extra over-report during slip episodes
  double slip_period_s = 40.0;      // a slip episode of slip_length_s every period
  double slip_length_s = 5.0;
  double wheel_speed_noise = 0.01;
  double wheel_yaw_scale_error = 0.04;
  double wheel_yaw_noise = 0.01;
  double gyro_bias_z = 0.003;       // rad/s
  double gyro_noise_density = 1.7e-4;
};

// Camera 1 m above the body origin, 0.3 m forward, looking forward and 20° down.
inline PointQuaternion rover_camera_extrinsic(double pitch_down_rad = 0.35) {
  const double c = std::cos(pitch_down_rad), s = std::sin(pitch_down_rad);
  Eigen::Matrix3d r;
  r.col(0) = Eigen::Vector3d(0, -1, 0);  // camera x (right)
  r.col(1) = Eigen::Vector3d(-s, 0, -c);  // camera y (down)
  r.col(2) = Eigen::Vector3d(c, 0, -s);   // camera z (forward)
  PointQuaternion e;
  e.t = Eigen::Vector3d(0.3, 0.0, 1.0);
  e.q = from_eigen_quaternion(Eigen::Quaterniond(r));
  return e;
}

inline vision::LensParams rover_lens_params() {
  vision::LensParams p;
  p.kind = vision::LensKind::kPinholeRadTan;
  p.width = 640;
  p.height = 480;
  p.fx = p.fy = 400.0;
  p.cx = 319.5;
  p.cy = 239.5;
  p.distortion = {-0.05, 0.01, 0.0, 0.0, 0.0};
  return p;
}

class World {
 public:
  explicit World(const WorldConfig& cfg) : cfg_(cfg), rng_(cfg.seed * 7919ULL + 11ULL) {
    if (!ok(vision::make_lens(rover_lens_params(), lens_))) std::abort();
    extrinsic_ = rover_camera_extrinsic();
    std::mt19937_64 rng(cfg.seed);
    std::normal_distribution<double> n01(0.0, 1.0);
    const double dt = 1.0 / cfg.can_rate_hz;
    const int steps = static_cast<int>(cfg.duration_s * cfg.can_rate_hz);
    times_.resize(static_cast<std::size_t>(steps + 1));
    poses_.resize(times_.size());
    inputs_.resize(times_.size());
    double x = 0, y = 0, yaw = 0, bias = cfg.gyro_bias_z;
    const double gyro_sigma = cfg.gyro_noise_density / std::sqrt(dt);
    for (int k = 0; k <= steps; ++k) {
      const double t = k * dt;
      if (k > 0) {
        // Truth over (t − dt, t]: an S of arcs (yaw rate ±0.06 rad/s), speed constant after a 2 s ramp.
        const double tm = t - 0.5 * dt;
        const double v = cfg.speed * std::min(1.0, tm / 2.0);
        const double w = 0.06 * std::sin(2.0 * M_PI * tm / 80.0) + 0.01;
        const double yaw_mid = yaw + 0.5 * w * dt;
        x += v * dt * std::cos(yaw_mid);
        y += v * dt * std::sin(yaw_mid);
        yaw += w * dt;
        const bool slipping = std::fmod(tm, cfg.slip_period_s) > cfg.slip_period_s - cfg.slip_length_s;
        estimation::RoverInput& u = inputs_[static_cast<std::size_t>(k)];
        const double slip = cfg.wheel_scale_error + cfg.slip_variation * std::sin(2.0 * M_PI * tm / 30.0) +
                            (slipping ? cfg.slip_extra : 0.0);
        u.forward_speed = v * (1.0 + slip) +
                          cfg.wheel_speed_noise * n01(rng);
        u.wheel_yaw_rate = w * (1.0 + cfg.wheel_yaw_scale_error) + cfg.wheel_yaw_noise * n01(rng);
        u.gyro = Eigen::Vector3d(gyro_sigma * n01(rng), gyro_sigma * n01(rng), w + bias + gyro_sigma * n01(rng));
        u.wheels_valid = true;
        u.gyro_valid = true;
        bias += 2e-5 * std::sqrt(dt) * n01(rng);
      }
      times_[static_cast<std::size_t>(k)] = t;
      PointQuaternion& p = poses_[static_cast<std::size_t>(k)];
      p.t = Eigen::Vector3d(x, y, 0.0);
      p.q = Eigen::Vector4d(std::cos(yaw / 2), 0, 0, std::sin(yaw / 2));
    }
    // Ground texture within 18 m of the path; rocks beside it.
    Eigen::Vector2d lo(1e9, 1e9), hi(-1e9, -1e9);
    for (const auto& p : poses_) {
      lo = lo.cwiseMin(p.t.head<2>());
      hi = hi.cwiseMax(p.t.head<2>());
    }
    lo -= Eigen::Vector2d(20, 20);
    hi += Eigen::Vector2d(20, 20);
    const int ground = static_cast<int>((hi - lo).prod() * cfg.ground_density);
    std::uniform_real_distribution<double> u01(0.0, 1.0);
    for (int i = 0; i < ground; ++i) {
      const Eigen::Vector2d g(lo.x() + (hi.x() - lo.x()) * u01(rng), lo.y() + (hi.y() - lo.y()) * u01(rng));
      if (distance_to_path(g) > 18.0) continue;
      add_point(Eigen::Vector3d(g.x(), g.y(), 0.02 * n01(rng)), false, rng);
    }
    double along = 4.0;
    int side = 1;
    for (std::size_t k = 1; k < poses_.size(); ++k) {
      const double s = cfg.speed * std::max(0.0, times_[k] - 1.0);
      if (s < along) continue;
      along += cfg.rock_spacing_m;
      const Eigen::Matrix3d r = poses_[k].rotation();
      const double lateral = side * (1.5 + 3.0 * u01(rng));
      side = -side;
      const Eigen::Vector3d base = poses_[k].t + r * Eigen::Vector3d(6.0 + 4.0 * u01(rng), lateral, 0.0);
      const double radius = 0.3 + 0.3 * u01(rng);
      const Eigen::Vector3d centre(base.x(), base.y(), 0.3 * radius);
      for (int j = 0; j < cfg.rock_points; ++j) {
        Eigen::Vector3d d(n01(rng), n01(rng), std::abs(n01(rng)));
        d.normalize();
        add_point(centre + radius * d, true, rng);
      }
    }
  }

  [[nodiscard]] int steps() const { return static_cast<int>(times_.size()) - 1; }
  [[nodiscard]] Timestamp time(int k) const { return Timestamp::from_seconds(times_[static_cast<std::size_t>(k)]); }
  [[nodiscard]] const PointQuaternion& pose(int k) const { return poses_[static_cast<std::size_t>(k)]; }
  [[nodiscard]] const estimation::RoverInput& input(int k) const { return inputs_[static_cast<std::size_t>(k)]; }
  [[nodiscard]] bool is_frame(int k) const { return k % cfg_.can_per_frame == 0; }
  [[nodiscard]] const vision::LensModel& lens() const { return *lens_.get(); }
  [[nodiscard]] const PointQuaternion& extrinsic() const { return extrinsic_; }
  [[nodiscard]] int point_count() const { return static_cast<int>(points_.size()); }
  [[nodiscard]] int rock_point_count() const { return static_cast<int>(std::count(rock_.begin(), rock_.end(), true)); }
  [[nodiscard]] double path_length() const {
    double s = 0;
    for (std::size_t k = 1; k < poses_.size(); ++k) s += (poses_[k].t - poses_[k - 1].t).norm();
    return s;
  }

  // The features the camera sees at step k (no heap).
  void observe(int k, vision::FeatureFrame& out) {
    const PointQuaternion cam = compose(pose(k), extrinsic_);
    const Eigen::Matrix3d rt = cam.rotation().transpose();
    std::normal_distribution<double> n01(0.0, 1.0);
    std::uniform_real_distribution<double> u01(0.0, 1.0);
    std::uniform_int_distribution<int> bit(0, 255);
    std::uniform_int_distribution<int> flips(0, cfg_.max_descriptor_flips);
    out.count = 0;
    const int budget = 480 - cfg_.clutter;
    for (std::size_t i = 0; i < points_.size() && out.count < budget; ++i) {
      const Eigen::Vector3d pc = rt * (points_[i] - cam.t);
      if (pc.z() < 0.5 || pc.z() > 20.0) continue;
      Eigen::Vector2d uv;
      if (!ok(lens_.get()->project(pc, uv))) continue;
      uv += cfg_.pixel_sigma * Eigen::Vector2d(n01(rng_), n01(rng_));
      if (!lens_.get()->in_image(uv, 4.0)) continue;
      vision::Descriptor256 d = descriptors_[i];
      const int nf = flips(rng_);
      for (int f = 0; f < nf; ++f) {
        const int b = bit(rng_);
        d.words[static_cast<std::size_t>(b / 64)] ^= 1ULL << static_cast<unsigned>(b % 64);
      }
      push(out, uv, d, static_cast<float>(1.0 + u01(rng_)));
    }
    for (int c = 0; c < cfg_.clutter && out.count < vision::kMaxFeatures; ++c) {
      vision::Descriptor256 d;
      for (auto& w : d.words) w = rng_();
      push(out, Eigen::Vector2d(10 + 620 * u01(rng_), 10 + 460 * u01(rng_)), d, static_cast<float>(u01(rng_)));
    }
  }

 private:
  static void push(vision::FeatureFrame& out, const Eigen::Vector2d& uv, const vision::Descriptor256& d, float response) {
    const auto i = static_cast<std::size_t>(out.count++);
    out.features[i] = vision::Feature{};
    out.features[i].x = static_cast<float>(uv.x());
    out.features[i].y = static_cast<float>(uv.y());
    out.features[i].response = response;
    out.descriptors[i] = d;
  }
  void add_point(const Eigen::Vector3d& p, bool rock, std::mt19937_64& rng) {
    points_.push_back(p);
    rock_.push_back(rock);
    vision::Descriptor256 d;
    for (auto& w : d.words) w = rng();
    descriptors_.push_back(d);
  }
  [[nodiscard]] double distance_to_path(const Eigen::Vector2d& g) const {
    double best = 1e18;
    for (std::size_t k = 0; k < poses_.size(); k += 25) best = std::min(best, (poses_[k].t.head<2>() - g).squaredNorm());
    return std::sqrt(best);
  }

  WorldConfig cfg_;
  std::mt19937_64 rng_;
  vision::LensStorage lens_;
  PointQuaternion extrinsic_;
  std::vector<double> times_;
  std::vector<PointQuaternion> poses_;
  std::vector<estimation::RoverInput> inputs_;
  std::vector<Eigen::Vector3d> points_;
  std::vector<bool> rock_;
  std::vector<vision::Descriptor256> descriptors_;
};

}  // namespace cairn::test
