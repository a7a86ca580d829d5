#pragma once
// What the range-bearing SLAM (slam2d.hpp) needs besides the data, in two places that never mix:
//   settings    config/range-bearing.yaml: one file for every recording (gates as χ² quantiles, the robust
//               weighting, the landmark probation, capacity, priors). Nothing in it describes a sensor or a vehicle.
//   calibration recording.yaml's `calibration:` section, written by the converter (cairn-mrclam encode,
//               cairn-convert mrclam / victoria-park): the range sensor's model and noise, and the vehicle's
//               odometry (its yaw-rate and speed scales and its noise densities).
// Both are read with fsw/app's checked configuration reader: every error names the file, the line and the key,
// and a key no reader asks for is an error. docs/configuration.md ("Range-bearing settings") and
// docs/recording-format.md ("calibration") document every key. Ground-side code: it allocates and throws.
#include <cstdint>
#include <filesystem>
#include <limits>
#include <string>

#include "cairn/estimation/planar_motion_model.hpp"

namespace cairn::mrclam {

// The p-quantile of χ²(dof) for dof 1..6, from its exact distribution function (bisection).
[[nodiscard]] double chi2_quantile(int dof, double p);

// A particle filter's own settings (`--estimator fastslam2` and `rbpf`, docs/estimators.md): what the EKF has no
// counterpart for. Its noise, gates, robust weighting and calibration are the EKF's, from the same file and recording.
struct FastSlamSettings {
  int particles = 30;               // M (the runner refuses more than CAIRN_MAX_PARTICLES)
  std::uint64_t seed = 1;           // the draws: one seed, one trajectory
  double resample_threshold = 0.5;  // resample when N_eff < resample_threshold · M; ≥ 1: after every scan
  bool estimate_turn_bias = false;  // differential drive: the turn-per-metre state as a Gaussian of each particle
};

struct RangeBearingSettings {
  // A sighting of the landmark it belongs to lies inside the gate with this probability: the update's χ² gate
  // and nearest-neighbour association's acceptance region.
  double gate_probability = 0.99;
  // Nearest neighbour (a detection without an id): outside this region of every landmark it starts a new one;
  // between the gate and it, it is ambiguous and dropped.
  double new_landmark_probability = 0.999999;
  // Robust weighting of every sighting: beyond a Mahalanobis distance of huber_k its R is scaled by NIS / huber_k²
  // (its NIS drops to about huber_k², its pull stays bounded); beyond the reject_probability quantile it is dropped.
  double huber_k = 1.0;
  double reject_probability = 1.0 - 1e-9;
  // A landmark started from a detection without an id that is seen fewer than probation_min_hits times in the
  // probation_scans scans after its creation is clutter and removed. Identified landmarks are not on probation.
  int probation_scans = 20;
  int probation_min_hits = 3;
  int state_capacity = 8 + 3 * 512;      // EKF states: the robot block and up to 512 landmarks
  double initial_position_sigma_m = 1e-3;
  double initial_attitude_sigma = 1e-4;  // every other pose state (quaternion components, z)
  double landmark_height_sigma_m = 1.0;  // planar: the unobserved height
  double planar_hold_sigma = 1e-5;       // per √s on z, q_x, q_y (the planar hold)
  bool estimate_turn_bias = true;        // differential drive: the turn-per-metre state k
  FastSlamSettings fastslam{};
  FastSlamSettings rbpf{100};  // seed 004's RBPF: the same settings, its own section (M = 100 in the paper)

  [[nodiscard]] double gate_chi2(int dof) const { return chi2_quantile(dof, gate_probability); }
  [[nodiscard]] double new_landmark_chi2() const { return chi2_quantile(2, new_landmark_probability); }
  [[nodiscard]] double reject_chi2() const { return chi2_quantile(2, reject_probability); }
};

// <CAIRN_SOURCE_DIR>/config/range-bearing.yaml
[[nodiscard]] std::filesystem::path default_range_bearing_config();
// Reads a range-bearing configuration; throws std::runtime_error("file:line: key: what was expected").
[[nodiscard]] RangeBearingSettings read_range_bearing_settings(const std::filesystem::path& file);

enum class RangeModel {
  kEuclidean,  // r_meas = offset + scale · r
  kDepth,      // r_meas = offset + scale · r cos b: a distance along the sensor axis (a camera's depth)
};

struct RangeSensorCalibration {
  RangeModel model = RangeModel::kEuclidean;
  double offset_m = 0.0;
  double scale = 1.0;
  double sigma_m = 0.05;           // σ_r = sigma_m + sigma_per_m · r
  double sigma_per_m = 0.0;
  double bearing_sigma_rad = 0.02;
  double min_range_m = 0.0;        // detections outside [min, max] are not used
  double max_range_m = std::numeric_limits<double>::infinity();
  std::string provenance;
};

enum class OdometryKind { kDifferential, kAckermann };

struct OdometryCalibration {
  OdometryKind kind = OdometryKind::kDifferential;
  double yaw_rate_scale = 1.0;     // differential: ω = yaw_rate_scale · ω_wheels
  double speed_scale = 1.0;        // v = speed_scale · v_wheels (or the Ackermann encoder speed)
  // Noise densities (σ of the rate averaged over Δt is σ/√Δt): speed, yaw rate, lateral slip; hold_sigma is a
  // setting (RangeBearingSettings::planar_hold_sigma), not a property of the vehicle.
  estimation::PlanarNoise noise{};
  double turn_bias_mean = 0.0;     // differential: prior mean of the turn per metre k, rad/m
  double turn_bias_sigma = 0.2;    // its prior σ (noise.yaw_per_metre_random_walk its walk)
  double steering_sigma = 0.0;     // Ackermann: steering noise density, rad·√s
  std::string provenance;
};

struct RecordingCalibration {
  RangeSensorCalibration range_sensor;
  OdometryCalibration odometry;
};

// recording.yaml's `calibration:` section of a recording folder. Throws std::runtime_error with file:line and key
// on a bad value, and a message that says to convert the recording again when the section is absent.
[[nodiscard]] RecordingCalibration read_recording_calibration(const std::filesystem::path& recording);
// The `calibration:` section as YAML text (what the converters append to recording.yaml).
[[nodiscard]] std::string calibration_yaml(const RecordingCalibration& calibration);

}  // namespace cairn::mrclam
