#pragma once
// The camera pipeline's settings: config/camera.yaml, one file for every camera recording (KITTI, EuRoC, VAMR,
// the cairn-sim rover). Nothing in it describes a lens or a vehicle: intrinsics, distortion and T_body_camera
// are calibration and come from each recording's recording.yaml. Read with fsw/app's checked configuration
// reader: every error names the file, the line and the key, and a key no reader asks for is an error.
// `--set SECTION.KEY=VALUE` overrides one value with the same checks. Ground-side code: it allocates and throws.
#include <filesystem>
#include <string>
#include <vector>

#include "cairn/slam/rover_slam.hpp"
#include "cairn/vision/feature_extractor.hpp"

namespace cairn::slam_cli {

// Which motion the run predicts with (cairn-slam's --motion after `auto` is resolved).
enum class CameraMotion { kOdometry, kGyro, kConstantVelocity };

struct CameraMapBudget {
  int target_in_view = 60;      // stop creating landmarks when this many are predicted in view
  int max_new_per_frame = 12;
  int max_point_updates = 50;   // point measurements per update
};

struct CameraSettings {
  // features
  int max_features = 400;
  int grid_cols = 16;
  int grid_rows = 12;
  int cell_cap = 8;
  // filter
  int state_capacity = 1200;
  int max_state_dim = 500;
  double initial_pose_variance = 1e-6;
  double initial_rate_variance = 1e-2;        // velocity and angular rate states 7..12
  double initial_gyro_bias_variance = 2.5e-5;  // states 13..15 (rover model)
  int update_iterations = 1;
  bool remove_mirrored = true;
  double release_sigma_ratio = 0.0;  // delayed use of inverse-depth points (EstimatorConfig)
  // depth_prior
  double rho0 = 0.1;
  double sigma_rho = 0.5;
  bool depth_from_map = false;
  int depth_min_map_points = 8;
  // measurement
  double pixel_sigma = 1.0;
  // association
  double chi2_gate = 9.21;
  int max_hamming = 50;
  double ratio = 0.8;
  bool best_of_recent = false;
  // map budget with odometry or gyro, and camera alone
  CameraMapBudget map_aided{};
  CameraMapBudget map_camera_only{120, 25, 80};
  // camera_only (constant velocity)
  double cv_sigma_v = 2.0;
  double cv_sigma_omega = 0.2;
  double cv_start_velocity_sigma = 1.0;
  // gyro_only
  double gyro_speed_sigma = 0.3;
  double gyro_bias_sigma = 0.1;
};

// <CAIRN_SOURCE_DIR>/config/camera.yaml
[[nodiscard]] std::filesystem::path default_camera_config();
// True when `file` declares `format: cairn-camera-config` (else it is taken for cairn-fsw's configuration).
[[nodiscard]] bool is_camera_config(const std::filesystem::path& file);
// Reads the file, then applies each "section.key=value" of `sets` in order; throws std::runtime_error with
// "file:line: section.key: what was expected", or "--set KEY=VALUE: ..." for an override.
[[nodiscard]] CameraSettings read_camera_settings(const std::filesystem::path& file,
                                                  const std::vector<std::string>& sets = {});
// The settings into the pipeline's configuration for the given motion (the start pose is left to the caller).
void apply_camera_settings(const CameraSettings& s, CameraMotion motion, slam::RoverSlamConfig& cfg,
                           vision::ExtractorConfig& xcfg);

}  // namespace cairn::slam_cli
