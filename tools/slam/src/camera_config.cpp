// The camera pipeline's settings file (camera_config.hpp).
#include "cairn/slam_cli/camera_config.hpp"

#include <yaml-cpp/yaml.h>

#include <array>
#include <charconv>
#include <cmath>
#include <stdexcept>
#include <string_view>

#include "cairn/app/config_reader.hpp"

namespace cairn::slam_cli {
namespace {

enum class Kind { kNumber, kInteger, kBoolean };

// One key of the file: where it sits, what it holds, its range, and where it goes. The file reader and --set
// both go through this table, so a key is checked the same way from either.
struct Key {
  std::string_view section;
  std::string_view name;
  Kind kind;
  double min;
  double max;
  void* (*field)(CameraSettings&);
};

#define CAIRN_FIELD(member) [](CameraSettings& s) -> void* { return &s.member; }
constexpr std::array kKeys{
    Key{"features", "max_features", Kind::kInteger, 1, vision::kMaxFeatures, CAIRN_FIELD(max_features)},
    Key{"features", "grid_cols", Kind::kInteger, 1, 64, CAIRN_FIELD(grid_cols)},
    Key{"features", "grid_rows", Kind::kInteger, 1, 64, CAIRN_FIELD(grid_rows)},
    Key{"features", "cell_cap", Kind::kInteger, 1, vision::kMaxFeatures, CAIRN_FIELD(cell_cap)},
    Key{"filter", "state_capacity", Kind::kInteger, 32, estimation::kStateCeiling, CAIRN_FIELD(state_capacity)},
    Key{"filter", "max_state_dim", Kind::kInteger, 32, estimation::kStateCeiling, CAIRN_FIELD(max_state_dim)},
    Key{"filter", "initial_pose_variance", Kind::kNumber, 1e-15, 1e3, CAIRN_FIELD(initial_pose_variance)},
    Key{"filter", "initial_rate_variance", Kind::kNumber, 1e-15, 1e3, CAIRN_FIELD(initial_rate_variance)},
    Key{"filter", "initial_gyro_bias_variance", Kind::kNumber, 1e-15, 1.0, CAIRN_FIELD(initial_gyro_bias_variance)},
    Key{"filter", "update_iterations", Kind::kInteger, 1, estimation::kMaxUpdateIterations, CAIRN_FIELD(update_iterations)},
    Key{"filter", "remove_mirrored", Kind::kBoolean, 0, 1, CAIRN_FIELD(remove_mirrored)},
    Key{"filter", "release_sigma_ratio", Kind::kNumber, 0.0, 1.0, CAIRN_FIELD(release_sigma_ratio)},
    Key{"depth_prior", "rho0_inv_m", Kind::kNumber, 1e-6, 1e3, CAIRN_FIELD(rho0)},
    Key{"depth_prior", "sigma_rho_inv_m", Kind::kNumber, 1e-6, 1e3, CAIRN_FIELD(sigma_rho)},
    Key{"depth_prior", "from_map", Kind::kBoolean, 0, 1, CAIRN_FIELD(depth_from_map)},
    Key{"depth_prior", "min_map_points", Kind::kInteger, 1, slam::RoverSlam::kMaxPredictions, CAIRN_FIELD(depth_min_map_points)},
    Key{"measurement", "pixel_sigma_px", Kind::kNumber, 1e-3, 100.0, CAIRN_FIELD(pixel_sigma)},
    Key{"association", "chi2_gate", Kind::kNumber, 0.1, 1e4, CAIRN_FIELD(chi2_gate)},
    Key{"association", "max_hamming", Kind::kInteger, 0, 256, CAIRN_FIELD(max_hamming)},
    Key{"association", "ratio", Kind::kNumber, 0.0, 1.0, CAIRN_FIELD(ratio)},
    Key{"association", "best_of_recent", Kind::kBoolean, 0, 1, CAIRN_FIELD(best_of_recent)},
    Key{"map_aided", "target_in_view", Kind::kInteger, 0, 1000, CAIRN_FIELD(map_aided.target_in_view)},
    Key{"map_aided", "max_new_per_frame", Kind::kInteger, 0, 1000, CAIRN_FIELD(map_aided.max_new_per_frame)},
    Key{"map_aided", "max_point_updates", Kind::kInteger, 0, 1000, CAIRN_FIELD(map_aided.max_point_updates)},
    Key{"map_camera_only", "target_in_view", Kind::kInteger, 0, 1000, CAIRN_FIELD(map_camera_only.target_in_view)},
    Key{"map_camera_only", "max_new_per_frame", Kind::kInteger, 0, 1000, CAIRN_FIELD(map_camera_only.max_new_per_frame)},
    Key{"map_camera_only", "max_point_updates", Kind::kInteger, 0, 1000, CAIRN_FIELD(map_camera_only.max_point_updates)},
    Key{"camera_only", "sigma_v_mps_per_sqrt_s", Kind::kNumber, 1e-6, 1e3, CAIRN_FIELD(cv_sigma_v)},
    Key{"camera_only", "sigma_omega_radps_per_sqrt_s", Kind::kNumber, 1e-6, 1e3, CAIRN_FIELD(cv_sigma_omega)},
    Key{"camera_only", "start_velocity_sigma_mps", Kind::kNumber, 1e-6, 1e3, CAIRN_FIELD(cv_start_velocity_sigma)},
    Key{"gyro_only", "speed_sigma_mps_per_sqrt_s", Kind::kNumber, 1e-6, 1e3, CAIRN_FIELD(gyro_speed_sigma)},
    Key{"gyro_only", "bias_sigma_radps", Kind::kNumber, 1e-9, 10.0, CAIRN_FIELD(gyro_bias_sigma)},
};
#undef CAIRN_FIELD

void store(const Key& k, CameraSettings& s, double v) {
  void* p = k.field(s);
  switch (k.kind) {
    case Kind::kNumber: *static_cast<double*>(p) = v; break;
    case Kind::kInteger: *static_cast<int*>(p) = static_cast<int>(v); break;
    case Kind::kBoolean: *static_cast<bool*>(p) = v != 0.0; break;
  }
}

void apply_set(const std::string& kv, CameraSettings& s) {
  const auto fail = [&](const std::string& why) { throw std::runtime_error("--set " + kv + ": " + why); };
  const auto eq = kv.find('=');
  if (eq == std::string::npos) fail("expected SECTION.KEY=VALUE");
  const std::string key = kv.substr(0, eq);
  const std::string value = kv.substr(eq + 1);
  const auto dot = key.find('.');
  const Key* k = nullptr;
  for (const Key& c : kKeys) {
    if (dot != std::string::npos && key.substr(0, dot) == c.section && key.substr(dot + 1) == c.name) k = &c;
  }
  if (k == nullptr) fail("unknown key '" + key + "' (keys: config/camera.yaml, docs/configuration.md)");
  double v = 0.0;
  if (k->kind == Kind::kBoolean) {
    if (value != "true" && value != "false") fail("expected true or false");
    v = value == "true" ? 1.0 : 0.0;
  } else {
    const auto [end, ec] = std::from_chars(value.data(), value.data() + value.size(), v);
    if (ec != std::errc{} || end != value.data() + value.size() || !std::isfinite(v)) fail("not a number");
    if (k->kind == Kind::kInteger && v != std::floor(v)) fail("expected an integer");
    if (v < k->min || v > k->max) {
      char buf[96];
      std::snprintf(buf, sizeof buf, "expected a value in [%g, %g]", k->min, k->max);
      fail(buf);
    }
  }
  store(*k, s, v);
}

}  // namespace

std::filesystem::path default_camera_config() {
  return std::filesystem::path(CAIRN_SOURCE_DIR) / "config" / "camera.yaml";
}

bool is_camera_config(const std::filesystem::path& file) {
  try {
    const YAML::Node root = YAML::LoadFile(file.string());
    return root.IsMap() && root["format"] && root["format"].IsScalar() &&
           root["format"].as<std::string>() == "cairn-camera-config";
  } catch (const YAML::Exception&) {
    return false;  // the cairn-fsw reader reports it with its line
  }
}

CameraSettings read_camera_settings(const std::filesystem::path& path, const std::vector<std::string>& sets) {
  app::ConfigFile file(path.string());
  if (!file.ok()) throw std::runtime_error(file.error());
  app::ConfigNode root = file.root();
  CameraSettings s;
  if (root.text("format") != "cairn-camera-config") root.error("format", "expected cairn-camera-config");
  (void)root.integer("version", 1, 1);
  for (std::size_t i = 0; i < kKeys.size();) {
    const std::string_view section = kKeys[i].section;
    app::ConfigNode node = root.section(section);
    for (; i < kKeys.size() && kKeys[i].section == section; ++i) {
      const Key& k = kKeys[i];
      switch (k.kind) {
        case Kind::kNumber: store(k, s, node.number(k.name, k.min, k.max)); break;
        case Kind::kInteger:
          store(k, s, static_cast<double>(node.integer(k.name, static_cast<std::int64_t>(k.min), static_cast<std::int64_t>(k.max))));
          break;
        case Kind::kBoolean: store(k, s, node.boolean(k.name) ? 1.0 : 0.0); break;
      }
    }
    node.finish();
  }
  root.finish();
  if (!file.ok()) throw std::runtime_error(file.error());
  for (const std::string& kv : sets) apply_set(kv, s);
  return s;
}

void apply_camera_settings(const CameraSettings& s, CameraMotion motion, slam::RoverSlamConfig& cfg,
                           vision::ExtractorConfig& xcfg) {
  xcfg.max_features = s.max_features;
  xcfg.grid_cols = s.grid_cols;
  xcfg.grid_rows = s.grid_rows;
  xcfg.cell_cap = s.cell_cap;
  cfg.estimator.capacity = s.state_capacity;
  cfg.max_state_dim = s.max_state_dim;
  cfg.estimator.p0_diag.fill(0.0);
  for (int i = 0; i < 7; ++i) cfg.estimator.p0_diag[static_cast<std::size_t>(i)] = s.initial_pose_variance;
  for (int i = 7; i < 13; ++i) cfg.estimator.p0_diag[static_cast<std::size_t>(i)] = s.initial_rate_variance;
  for (int i = 13; i < 16; ++i) cfg.estimator.p0_diag[static_cast<std::size_t>(i)] = s.initial_gyro_bias_variance;
  cfg.estimator.update_iterations = s.update_iterations;
  cfg.estimator.remove_mirrored = s.remove_mirrored;
  cfg.estimator.release_sigma_ratio = s.release_sigma_ratio;
  cfg.estimator.rho0 = s.rho0;
  cfg.estimator.sigma_rho = s.sigma_rho;
  cfg.depth_prior.mode = s.depth_from_map ? slam::DepthPriorMode::kFromMap : slam::DepthPriorMode::kFixed;
  cfg.depth_prior.min_points = s.depth_min_map_points;
  cfg.pixel_sigma = s.pixel_sigma;
  cfg.association.chi2_gate = s.chi2_gate;
  cfg.association.max_distance = s.max_hamming;
  cfg.association.ratio = static_cast<float>(s.ratio);
  cfg.association.best_of_recent = s.best_of_recent;
  const CameraMapBudget& map = motion == CameraMotion::kConstantVelocity ? s.map_camera_only : s.map_aided;
  cfg.target_in_view = map.target_in_view;
  cfg.max_new_per_frame = map.max_new_per_frame;
  cfg.max_point_updates = map.max_point_updates;
  if (motion == CameraMotion::kConstantVelocity) {
    cfg.constant_velocity.sigma_v = s.cv_sigma_v;
    cfg.constant_velocity.sigma_omega = s.cv_sigma_omega;
    const double sv0 = s.cv_start_velocity_sigma;
    for (int i = 7; i < 10; ++i) cfg.estimator.p0_diag[static_cast<std::size_t>(i)] = sv0 * sv0;
  }
  if (motion == CameraMotion::kGyro) {
    cfg.noise.fallback_speed_sigma = s.gyro_speed_sigma;
    const double sb = s.gyro_bias_sigma;
    for (int i = 13; i < 16; ++i) cfg.estimator.p0_diag[static_cast<std::size_t>(i)] = sb * sb;
  }
}

}  // namespace cairn::slam_cli
