// FastSLAM 2.0 and seed 004's RBPF on a range-bearing recording, and the `--estimator` dispatch (see
// particle_slam.hpp).
#include "cairn/mrclam/particle_slam.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <memory>

#include "cairn/particle/fastslam2.hpp"
#include "cairn/particle/rbpf.hpp"
#include "slam2d_recording.hpp"
#include "slam2d_replay.hpp"

namespace cairn::mrclam {
namespace {

namespace est = cairn::estimation;
namespace pf = cairn::particle;

// The perceptual range of the visibility counter: p_d(r) from the histogram of the recording's own detection
// ranges inside the calibrated window, in kDetectionProfileBins bins up to the farthest of them
// (detection_profile.hpp); beyond it p_d = 0.
pf::DetectionProfile detection_profile(const Slam2dRecording& rec, const RangeSensorCalibration& sensor) {
  std::array<double, pf::kDetectionProfileBins> counts{};
  double farthest = 0.0;
  for (const Slam2dDetection& d : rec.dets) {
    if (slam2d_in_range(sensor, d)) farthest = std::max(farthest, d.range);
  }
  const double bin_m = farthest / (pf::kDetectionProfileBins - 0.5);  // the farthest in the middle of the last bin
  if (!(bin_m > 0.0)) return {};
  for (const Slam2dDetection& d : rec.dets) {
    if (!slam2d_in_range(sensor, d)) continue;
    const auto k = static_cast<std::size_t>(std::min(d.range / bin_m, pf::kDetectionProfileBins - 1.0));
    counts[k] += 1.0;
  }
  pf::DetectionProfile profile;
  (void)pf::detection_profile_from_counts(counts, bin_m, profile);
  return profile;
}

// The particle filter behind the replay's filter interface (slam2d_replay.hpp): FastSLAM 2.0, or with `rbpf`
// seed 004's RBPF (rbpf.hpp: the motion-model proposal, tracking for more than 5 scans before integration). A
// detection with a landmark id carries that id as its key (keys are > 0: associated by key); one without (id 0)
// carries none (maximum-likelihood association with the candidate pool). Range-bearing recordings have no
// descriptors, so the RBPF runs with descriptor dimension 0: a key is the association (MRCLAM's barcodes),
// else maximum likelihood inside the gate (Victoria Park's trees).
class FastSlamFilter {
 public:
  FastSlamFilter(const Slam2dRecording& rec, const Slam2dOptions& o, bool rbpf)
      : range_sensor_(o.calibration.range_sensor) {
    const RangeBearingSettings& s = o.settings;
    const FastSlamSettings& pf_settings = rbpf ? s.rbpf : s.fastslam;
    const OdometryCalibration& odometry = o.calibration.odometry;
    bias_ = pf_settings.estimate_turn_bias && s.estimate_turn_bias && !rec.ackermann;
    const bool bias = bias_;
    const int robot_dim = est::robot::kPoseDim + (bias ? 1 : 0);
    pf::FastSlamConfig c;
    c.particles = pf_settings.particles;
    c.landmark_capacity = std::clamp((s.state_capacity - robot_dim) / 3, 1, pf::kMaxParticleLandmarks);
    c.candidate_capacity = 32;
    c.sensor = rec.sensor;
    c.seed = pf_settings.seed;
    c.resample_threshold = pf_settings.resample_threshold;
    c.gate_chi2 = s.gate_chi2(2);
    c.new_landmark_chi2 = s.new_landmark_chi2();
    c.huber_chi2 = s.huber_k * s.huber_k;
    c.huber_reject_chi2 = s.reject_chi2();
    c.visible_max_range = range_sensor_.max_range_m;
    c.detection = detection_profile(rec, range_sensor_);
    if (rbpf) c = pf::rbpf_config(c, 0);
    pf::PoseVector x0 = pf::PoseVector::Zero();
    x0 << rec.start.x(), rec.start.y(), rec.start.z(), bias ? odometry.turn_bias_mean : 0.0;
    // The EKF runner's start covariance: σ_p² in position; σ_a on each quaternion component is 2 σ_a in yaw.
    const double sp = s.initial_position_sigma_m, sa = s.initial_attitude_sigma;
    pf::PoseMatrix p0 = pf::PoseMatrix::Zero();
    p0.diagonal() << sp * sp, sp * sp, 4.0 * sa * sa, bias ? odometry.turn_bias_sigma * odometry.turn_bias_sigma : 0.0;
    const Status st = filter_.init(c, x0, p0, bias ? 4 : 3);
    if (!ok(st)) {
      throw std::runtime_error(std::string(rbpf ? "rbpf" : "fastslam2") +
                               ": the filter rejects its configuration: " + to_string(st));
    }
  }

  [[nodiscard]] Status predict(const est::MotionModel& model, const est::MotionInput& u, double dt) noexcept {
    return filter_.predict(model, u, dt);
  }

  void process_scan(std::span<const Slam2dDetection> scan, Slam2dResult& r) noexcept {
    std::array<pf::Observation, pf::kMaxScanObservations> obs{};
    std::size_t n = 0;
    for (const Slam2dDetection& d : scan) {
      if (n == obs.size()) break;
      if (!slam2d_in_range(range_sensor_, d)) continue;
      ++r.detections_used;
      pf::Observation& z = obs[n++];
      z.z.range = d.range;
      z.z.bearing = d.bearing;
      z.r = slam2d_detection_noise(range_sensor_, d.range);
      z.key = d.id;
    }
    if (!ok(filter_.update(std::span<const pf::Observation>(obs.data(), n)))) ++r.update_failures;
  }

  [[nodiscard]] Eigen::Vector3d pose() const noexcept {
    const pf::PoseVector m = filter_.mean_pose();
    return {m(pf::kX), m(pf::kY), m(pf::kYaw)};
  }
  [[nodiscard]] bool pose_covariance(Eigen::Matrix3d& p) const noexcept {
    p = filter_.pose_covariance().topLeftCorner<3, 3>();
    return true;
  }
  [[nodiscard]] int landmark_count() const noexcept {
    return static_cast<int>(filter_.landmarks(filter_.best_particle()).size());
  }
  [[nodiscard]] const pf::FastSlam2& filter() const noexcept { return filter_; }
  [[nodiscard]] bool turn_bias() const noexcept { return bias_; }

 private:
  bool bias_ = false;
  const RangeSensorCalibration& range_sensor_;
  pf::FastSlam2 filter_;
};

}  // namespace

bool parse_estimator_kind(const std::string& name, EstimatorKind& kind) {
  if (name == "ekf") {
    kind = EstimatorKind::kEkf;
  } else if (name == "fastslam2") {
    kind = EstimatorKind::kFastSlam2;
  } else if (name == "rbpf") {
    kind = EstimatorKind::kRbpf;
  } else if (name == "me") {
    kind = EstimatorKind::kMinimumEnergy;
  } else {
    return false;
  }
  return true;
}

const char* estimator_name(EstimatorKind kind) {
  switch (kind) {
    case EstimatorKind::kEkf: return "ekf";
    case EstimatorKind::kFastSlam2: return "fastslam2";
    case EstimatorKind::kRbpf: return "rbpf";
    case EstimatorKind::kMinimumEnergy: return "me";
  }
  return "?";
}

namespace {

Slam2dResult run_particle_filter(const std::filesystem::path& recording, const Slam2dOptions& options, bool rbpf) {
  const Slam2dRecording rec = load_slam2d_recording(recording, options);
  const char* name = rbpf ? "rbpf" : "fastslam2";
  const int particles = (rbpf ? options.settings.rbpf : options.settings.fastslam).particles;
  if (particles < 1 || particles > pf::kMaxParticles) {
    throw UnsupportedRecording(std::string(name) + ": --particles must be 1.." + std::to_string(pf::kMaxParticles) +
                               " (CAIRN_MAX_PARTICLES)");
  }
  Slam2dResult r;
  r.detections_malformed = rec.detections_malformed;
  r.first_malformed_detection = rec.first_malformed_detection;
  r.can_malformed = rec.can_malformed;
  r.first_malformed_can_line = rec.first_malformed_can_line;
  auto runner = std::make_unique<FastSlamFilter>(rec, options, rbpf);
  replay_slam2d(rec, options, *runner, r);
  // Counts per particle (the filter sums them over the M particles); the map is the best particle's.
  const pf::FastSlam2& f = runner->filter();
  const pf::FastSlamHealth& h = f.health();
  const auto per_particle = [&](std::uint64_t v) { return static_cast<std::size_t>(v / static_cast<std::uint64_t>(f.particle_count())); };
  r.accepted = per_particle(h.associated);
  r.gated = per_particle(h.gated);
  r.ambiguous = per_particle(h.ambiguous);
  r.created = per_particle(h.landmarks_created + h.promoted);
  r.removed = per_particle(h.landmarks_deleted);
  r.update_failures += per_particle(h.numerical_failures);
  const int best = f.best_particle();
  for (const pf::ParticleLandmark& l : f.landmarks(best)) {
    MapPoint m;
    m.identified = l.key > 0;
    m.source_id = m.identified ? l.key : static_cast<std::int64_t>(r.map.size());
    m.x = l.mean.x();
    m.y = l.mean.y();
    m.var_x = l.cov(0, 0);
    m.var_y = l.cov(1, 1);
    r.map.push_back(m);
  }
  r.landmarks = static_cast<int>(r.map.size());
  score_slam2d(rec, options, r);
  return r;
}

}  // namespace

Slam2dResult run_fastslam2(const std::filesystem::path& recording, const Slam2dOptions& options) {
  return run_particle_filter(recording, options, false);
}

Slam2dResult run_rbpf(const std::filesystem::path& recording, const Slam2dOptions& options) {
  return run_particle_filter(recording, options, true);
}

Slam2dResult run_planar_estimator(EstimatorKind kind, const std::filesystem::path& recording,
                                  const Slam2dOptions& options) {
  switch (kind) {
    case EstimatorKind::kEkf: return run_slam2d(recording, options);
    case EstimatorKind::kFastSlam2: return run_fastslam2(recording, options);
    case EstimatorKind::kRbpf: return run_rbpf(recording, options);
    case EstimatorKind::kMinimumEnergy: return run_minimum_energy(recording, options);
  }
  throw UnsupportedRecording("unknown estimator");
}

}  // namespace cairn::mrclam
