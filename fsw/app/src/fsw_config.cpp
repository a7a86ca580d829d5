#include "cairn/app/fsw_config.hpp"

#include <algorithm>
#include <array>

#include <cmath>
#include <numbers>

#include <Eigen/Geometry>

#include "cairn/app/config_reader.hpp"
#include "cairn/vision/simd.hpp"

namespace cairn::app {
namespace {

Duration ms(double v) { return Duration::from_seconds(v * 1e-3); }

void read_rover(ConfigNode n, FswConfig& c) {
  odometry::WheelGeometry& w = c.odometry.wheels;
  w.wheel_radius_m = n.number("wheel_radius_m", 0.01, 5.0);
  w.track_width_m = n.number("track_width_m", 0.05, 10.0);
  w.ticks_per_revolution = static_cast<double>(n.integer("ticks_per_revolution", 1, 1 << 23));
  c.odometry.wheel_timeout = ms(n.number_or("wheel_timeout_ms", 50.0, 1.0, 10'000.0));
  estimation::RoverNoise& noise = c.estimator.noise;
  noise.speed_sigma = n.number_or("speed_sigma_mps", noise.speed_sigma, 1e-6, 10.0);
  noise.lateral_sigma = n.number_or("lateral_sigma_mps", noise.lateral_sigma, 1e-6, 10.0);
  noise.wheel_yaw_rate_sigma = n.number_or("wheel_yaw_rate_sigma_radps", noise.wheel_yaw_rate_sigma, 1e-6, 10.0);
  noise.fallback_speed_sigma = n.number_or("fallback_speed_sigma", noise.fallback_speed_sigma, 1e-6, 100.0);
  noise.slip_threshold = n.number_or("slip_threshold_radps", noise.slip_threshold, 1e-6, 100.0);
  noise.slip_inflation = n.number_or("slip_inflation", noise.slip_inflation, 1.0, 1000.0);
  noise.silence_propagation_s =
      n.number_or("silence_propagation_ms", noise.silence_propagation_s * 1e3, 0.0, 600'000.0) * 1e-3;
  noise.silence_speed_sigma = n.number_or("silence_speed_sigma", noise.silence_speed_sigma, 1e-6, 100.0);
  noise.silence_hold_sigma = n.number_or("silence_hold_sigma_m", noise.silence_hold_sigma, 1e-6, 100.0);
  noise.silence_hold_speed_sigma =
      n.number_or("silence_hold_speed_sigma_mps", noise.silence_hold_speed_sigma, 1e-6, 100.0);
  n.finish();
}

void read_gyro(ConfigNode n, FswConfig& c) {
  c.odometry.use_gyro = n.boolean("enabled");
  c.odometry.gyro.scale = n.number_or("scale", 1.0, 1e-6, 1e6);
  if (n.has("body_from_sensor")) {
    const std::vector<double> m = n.numbers("body_from_sensor", 9, -1.0 - 1e-9, 1.0 + 1e-9);
    Eigen::Matrix3d r;
    for (int i = 0; i < 9; ++i) {
      c.odometry.gyro.body_from_sensor[static_cast<std::size_t>(i)] = m[static_cast<std::size_t>(i)];
      r(i / 3, i % 3) = m[static_cast<std::size_t>(i)];
    }
    if ((r * r.transpose() - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() > 1e-6 ||
        std::abs(r.determinant() - 1.0) > 1e-6) {
      n.error("body_from_sensor", "expected a rotation matrix (orthonormal rows, determinant +1)");
    }
  }
  estimation::RoverNoise& noise = c.estimator.noise;
  noise.gyro_noise_density = n.number("noise_density", 1e-9, 1.0);
  noise.gyro_bias_random_walk = n.number("bias_random_walk", 1e-12, 1.0);
  c.odometry.gyro_timeout = ms(n.number_or("timeout_ms", 25.0, 1.0, 10'000.0));
  n.finish();
}

void read_can(ConfigNode n, FswConfig& c) {
  c.can.interface = n.text_or("interface", "can0");
  if (c.can.interface.size() > 15) n.error("interface", "expected an interface name of at most 15 characters");
  c.can.dbc_path = n.path("dbc");
  c.can.messages = n.texts_or_empty("messages");
  (void)n.text_or("bitrate_note", "");
  c.can.max_frames_per_cycle = static_cast<std::uint32_t>(n.integer_or("max_frames_per_cycle", 16, 1, 1024));
  c.odometry.fusion_horizon = ms(n.number_or("fusion_horizon_ms", 60.0, 0.0, 1000.0));
  n.finish();
}

void read_lens(ConfigNode n, FswConfig& c) {
  vision::LensParams& lens = c.camera.lens;
  lens = vision::LensParams{};
  lens.width = c.camera.width;
  lens.height = c.camera.height;
  const int model = n.choice("model", {"pinhole", "equidistant", "omni"});
  const std::vector<double> k = n.numbers("intrinsics", 4, -1e6, 1e6);
  lens.fx = k[0];
  lens.fy = k[1];
  lens.cx = k[2];
  lens.cy = k[3];
  if (!(lens.fx > 0.0) || !(lens.fy > 0.0)) n.error("intrinsics", "expected positive focal lengths fx, fy");
  const int distortion = n.choice_or("distortion_model", 0, {"none", "radtan", "equidistant", "radial-pixel"});
  const std::vector<double> d = n.has("distortion") ? n.numbers("distortion", -1, -1e3, 1e3) : std::vector<double>{};
  switch (model) {
    case 0: lens.kind = vision::LensKind::kPinholeRadTan; break;
    case 1: lens.kind = vision::LensKind::kKannalaBrandt; break;
    default: lens.kind = vision::LensKind::kUnifiedOmni; break;
  }
  if (model == 2) lens.xi = n.number("xi", 0.0, 10.0);
  if (model == 2) lens.skew = n.number_or("skew", 0.0, -1e4, 1e4);
  // Which coefficient counts each combination takes (vision::LensParams::distortion order).
  std::size_t min_terms = 0, max_terms = 0;
  const char* expected = "";
  if (distortion == 0) {
    expected = "no coefficients for distortion_model none";
  } else if (distortion == 1 && model != 1) {
    min_terms = 4;
    max_terms = model == 2 ? 4 : 5;
    expected = model == 2 ? "4 coefficients k1, k2, p1, p2" : "4 or 5 coefficients k1, k2, p1, p2[, k3]";
  } else if (distortion == 2 && model == 1) {
    min_terms = max_terms = 4;
    expected = "4 coefficients k1..k4";
  } else if (distortion == 3 && model == 0) {
    min_terms = max_terms = 2;
    expected = "2 coefficients k1 [1/px^2], k2 [1/px^4]";
    lens.kind = vision::LensKind::kPinholeRadialPixel;
  } else if (distortion == 3) {
    n.error("distortion_model", "distortion_model radial-pixel needs lens model pinhole");
  } else {
    n.error("distortion_model", model == 1 ? "the equidistant lens takes distortion_model equidistant (or none)"
                                           : "distortion_model equidistant needs lens model equidistant");
  }
  if (d.size() < min_terms || d.size() > max_terms) {
    n.error("distortion", std::string("expected ") + expected + ", got " + std::to_string(d.size()));
  }
  for (std::size_t i = 0; i < d.size() && i < lens.distortion.size(); ++i) lens.distortion[i] = d[i];
  n.finish();
}

void read_camera(ConfigNode n, FswConfig& c) {
  const int driver = n.choice("driver", {"v4l2", "aravis", "replay"});
  c.camera.driver = static_cast<CameraDriver>(driver);
  c.camera.device = n.text_or("device", driver == 0 ? "/dev/video0" : "");
  c.camera.width = static_cast<std::int32_t>(n.integer("width", 16, 4096));
  c.camera.height = static_cast<std::int32_t>(n.integer("height", 16, 4096));
  c.camera.rate_hz = n.number("rate_hz", 0.1, 1000.0);
  const int format = n.choice_or("pixel_format", 0, {"mono8", "mono16", "yuyv"});
  c.camera.pixel_format = format == 0 ? hal::PixelFormat::kMono8
                                      : (format == 1 ? hal::PixelFormat::kMono16 : hal::PixelFormat::kYuyv);
  if (driver == 1 && format == 2) n.error("pixel_format", "expected mono8 or mono16 for the aravis driver");
  c.camera.pool_slots = static_cast<std::uint32_t>(n.integer_or("pool_slots", 4, 2, 32));
  read_lens(n.section("lens"), c);
  const std::vector<double> t = n.numbers("T_body_camera", 16, -1e3, 1e3);
  std::array<double, 16> m{};
  for (std::size_t i = 0; i < 16; ++i) m[i] = t[i];
  if (!pose_from_matrix(m, c.camera.eta_body_camera)) {
    n.error("T_body_camera", "expected a rigid transform: an orthonormal rotation (determinant +1) and last row 0 0 0 1");
  }
  n.finish();
}

void read_features(ConfigNode n, FswConfig& c) {
  vision::ExtractorConfig& f = c.features;
  f.max_width = c.camera.width;
  f.max_height = c.camera.height;
  f.levels = static_cast<std::int32_t>(n.integer_or("levels", f.levels, 1, 8));
  f.fast_threshold = static_cast<std::int32_t>(n.integer_or("fast_threshold", f.fast_threshold, 1, 255));
  f.fast_threshold_low = static_cast<std::int32_t>(n.integer_or("fast_threshold_low", f.fast_threshold_low, 0, 255));
  f.grid_cols = static_cast<std::int32_t>(n.integer_or("grid_cols", f.grid_cols, 1, 64));
  f.grid_rows = static_cast<std::int32_t>(n.integer_or("grid_rows", f.grid_rows, 1, 64));
  f.cell_cap = static_cast<std::int32_t>(n.integer_or("cell_cap", f.cell_cap, 1, 1024));
  f.max_features = static_cast<std::int32_t>(n.integer_or("max_features", f.max_features, 1, vision::kMaxFeatures));
  f.subpixel = n.boolean_or("subpixel", f.subpixel);
  // The kernels (fsw/vision simd.hpp): the same features either way; scalar keeps the reference loops, sse2 (x86-64
  // only) the 16-byte lanes of the rover's NEON, to measure the rover's front end on a host.
  constexpr std::array<vision::SimdMode, 3> kSimdModes{vision::SimdMode::kAuto, vision::SimdMode::kScalar,
                                                       vision::SimdMode::kSse2};
  f.simd = kSimdModes[static_cast<std::size_t>(n.choice_or("simd", 0, {"auto", "scalar", "sse2"}))];
  if (!vision::simd::has_table(f.simd)) n.error("simd", "sse2 is an x86-64 table; this build has auto or scalar");
  n.finish();
}

void read_estimator(ConfigNode n, FswConfig& c) {
  slam::RoverSlamConfig& s = c.estimator;
  estimation::EstimatorConfig& e = s.estimator;
  s.vision_enabled = n.boolean_or("vision_enabled", true);
  // odometry: wheels + gyro predict (the rover's model); constant_velocity: a camera alone (no CAN), §6.2.
  s.motion = n.choice_or("motion", 0, {"odometry", "constant_velocity"}) == 0 ? slam::RoverMotion::kOdometry
                                                                              : slam::RoverMotion::kConstantVelocity;
  s.constant_velocity.sigma_v = n.number_or("cv_sigma_v", s.constant_velocity.sigma_v, 1e-6, 100.0);
  s.constant_velocity.sigma_omega = n.number_or("cv_sigma_omega", s.constant_velocity.sigma_omega, 1e-6, 100.0);
  e.capacity = static_cast<int>(n.integer_or("state_capacity", estimation::kDefaultStateCapacity,
                                             estimation::kMaxRobotDim, estimation::kDefaultStateCapacity));
  e.max_landmarks = static_cast<int>(n.integer_or("max_landmarks", estimation::kMaxLandmarks, 1,
                                                  estimation::kMaxLandmarks));
  s.max_state_dim = static_cast<int>(n.integer_or("max_state_dim", s.max_state_dim, estimation::kRoverDim, e.capacity));
  s.max_point_updates = static_cast<int>(n.integer_or("max_point_updates", s.max_point_updates, 0,
                                                      estimation::kMaxMeasurementRows / 2));
  s.rigid_bodies = n.boolean_or("rigid_bodies", s.rigid_bodies);
  s.ransac = n.boolean_or("ransac", s.ransac);
  s.pixel_sigma = n.number_or("pixel_sigma", 1.0, 0.01, 100.0);
  ConfigNode a = n.optional_section("association");
  s.association.chi2_gate = a.number_or("chi2_gate", s.association.chi2_gate, 0.1, 1000.0);
  s.association.max_distance = static_cast<std::int32_t>(a.integer_or("max_hamming", s.association.max_distance, 0, 256));
  s.association.ratio = static_cast<float>(a.number_or("ratio", s.association.ratio, 0.01, 1.0));
  a.finish();
  ConfigNode id = n.optional_section("inverse_depth");
  e.rho0 = id.number_or("rho0", e.rho0, 1e-6, 100.0);
  e.sigma_rho = id.number_or("sigma_rho", e.sigma_rho, 1e-6, 100.0);
  e.linearity_threshold = id.number_or("linearity_threshold", e.linearity_threshold, 1e-6, 10.0);
  e.release_sigma_ratio = id.number_or("release_sigma_ratio", e.release_sigma_ratio, 0.0, 1.0);
  id.finish();
  e.confirm_hits = static_cast<std::uint32_t>(n.integer_or("confirm_hits", e.confirm_hits, 1, 1000));
  e.delete_after_misses = static_cast<std::uint32_t>(n.integer_or("delete_after_misses", e.delete_after_misses, 1, 100000));
  // Lost mode and track-before-integrate (RoverSlamConfig; docs/configuration.md, "Estimator").
  ConfigNode lost = n.optional_section("lost");
  s.lost_min_matches = static_cast<int>(lost.integer_or("min_matches", s.lost_min_matches, 0, 1000));
  s.lost_after_frames = static_cast<int>(lost.integer_or("after_frames", s.lost_after_frames, 1, 100000));
  s.lost_reinitialise = lost.boolean_or("reinitialise", s.lost_reinitialise);
  s.lost_reinit_min_features =
      static_cast<int>(lost.integer_or("reinit_min_features", s.lost_reinit_min_features, 1, 100000));
  s.lost_recover_min_matches =
      static_cast<int>(lost.integer_or("recover_min_matches", s.lost_recover_min_matches, 0, 1000));
  s.lost_relocalise = lost.boolean_or("relocalise", s.lost_relocalise);
  ConfigNode reloc = lost.optional_section("relocalisation");
  s.relocalisation.max_distance =
      static_cast<std::int32_t>(reloc.integer_or("max_hamming", s.relocalisation.max_distance, 0, 256));
  s.relocalisation.ratio = static_cast<float>(reloc.number_or("ratio", s.relocalisation.ratio, 0.01, 1.0));
  s.relocalisation.max_hypotheses =
      static_cast<int>(reloc.integer_or("max_hypotheses", s.relocalisation.max_hypotheses, 1, 10000));
  s.relocalisation.threshold_px = reloc.number_or("threshold_px", s.relocalisation.threshold_px, 0.1, 100.0);
  s.relocalisation.min_inliers = static_cast<int>(reloc.integer_or("min_inliers", s.relocalisation.min_inliers, 4, 1000));
  s.lost_reloc_max_depth_ratio =
      reloc.number_or("max_depth_ratio", s.lost_reloc_max_depth_ratio, 1e-3, 10.0);
  reloc.finish();
  lost.finish();
  ConfigNode tbi = n.optional_section("track_before_integrate");
  s.tbi_frames = static_cast<int>(tbi.integer_or("frames", s.tbi_frames, 0, 100));
  s.tbi_search_radius_px = tbi.number_or("search_radius_px", s.tbi_search_radius_px, 1.0, 1000.0);
  s.tbi_max_misses = static_cast<int>(tbi.integer_or("max_misses", s.tbi_max_misses, 0, 100));
  tbi.finish();

  e.robot_dim = estimation::kRoverDim;
  e.x0.fill(0.0);
  ConfigNode pose = n.optional_section("initial_pose");
  std::vector<double> p = pose.has("position") ? pose.numbers("position", 3, -1e7, 1e7) : std::vector<double>{0, 0, 0};
  std::vector<double> q = pose.has("quaternion") ? pose.numbers("quaternion", 4, -1.0, 1.0)
                                                 : std::vector<double>{1, 0, 0, 0};
  const double qn = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
  if (std::abs(qn - 1.0) > 1e-6) pose.error("quaternion", "expected a unit quaternion (w, x, y, z)");
  for (int i = 0; i < 3; ++i) e.x0[static_cast<std::size_t>(i)] = p[static_cast<std::size_t>(i)];
  for (int i = 0; i < 4; ++i) e.x0[static_cast<std::size_t>(3 + i)] = q[static_cast<std::size_t>(i)] / (qn > 0 ? qn : 1.0);
  pose.finish();
  ConfigNode sigma = n.optional_section("initial_sigma");
  const double sp = sigma.number_or("position_m", 1e-3, 1e-9, 1e3);
  const double sa = sigma.number_or("attitude_rad", 1e-3, 1e-9, 10.0);
  const double sv = sigma.number_or("velocity_mps", 0.1, 1e-9, 100.0);
  const double sw = sigma.number_or("angular_rate_radps", 0.01, 1e-9, 100.0);
  const double sb = sigma.number_or("gyro_bias_radps", 5e-3, 1e-9, 10.0);
  sigma.finish();
  e.p0_diag.fill(0.0);
  using namespace estimation::robot;
  for (int i = 0; i < 3; ++i) {
    e.p0_diag[static_cast<std::size_t>(kPosition + i)] = sp * sp;
    e.p0_diag[static_cast<std::size_t>(kVelocity + i)] = sv * sv;
    e.p0_diag[static_cast<std::size_t>(kAngularVelocity + i)] = sw * sw;
    e.p0_diag[static_cast<std::size_t>(kGyroBias + i)] = sb * sb;
  }
  // The quaternion block: an attitude σ of sa rad is a quaternion-component σ of about sa/2.
  for (int i = 0; i < 4; ++i) e.p0_diag[static_cast<std::size_t>(kQuaternion + i)] = 0.25 * sa * sa;
  n.finish();
}

// executive.groups: a sequence of {name, core, tasks}; every task in exactly one group, the tasks other than
// camera_rx in one group (they share the estimator's state), at most exec::kMaxGroups groups. The main group
// (the one holding estimate) runs on the main thread.
void read_groups(ConfigNode& n, FswConfig& c) {
  c.groups.clear();
  c.main_group = 0;
  if (!n.has("groups")) {
    GroupSettings all;
    all.name = "main";
    all.tasks.fill(true);
    c.groups.push_back(all);
    return;
  }
  std::vector<ConfigNode> items = n.sequence("groups");
  if (items.empty()) n.error("groups", "expected at least one group");
  if (items.size() > exec::kMaxGroups) {
    n.error("groups", "expected at most " + std::to_string(exec::kMaxGroups) + " groups");
  }
  std::array<int, kTaskCount> group_of{};
  group_of.fill(-1);
  for (std::size_t g = 0; g < items.size(); ++g) {
    ConfigNode& item = items[g];
    GroupSettings gs;
    gs.name = item.text("name");
    gs.core = static_cast<int>(item.integer_or("core", -1, -1, 1023));
    for (const std::string& task : item.texts_or_empty("tasks")) {
      std::size_t id = kTaskCount;
      for (std::size_t i = 0; i < kTaskCount; ++i) {
        if (task == kTaskNames[i]) id = i;
      }
      if (id == kTaskCount) {
        item.error("tasks", "unknown task '" + task + "' (expected can_rx, camera_rx, estimate, telemetry, health)");
        continue;
      }
      if (group_of[id] >= 0) {
        item.error("tasks", "task '" + task + "' is already in group '" + c.groups[static_cast<std::size_t>(group_of[id])].name + "'");
        continue;
      }
      group_of[id] = static_cast<int>(g);
      gs.tasks[id] = true;
    }
    for (const GroupSettings& other : c.groups) {
      if (other.name == gs.name) item.error("name", "another group is called '" + gs.name + "'");
    }
    item.finish();
    c.groups.push_back(gs);
  }
  if (items.empty()) return;
  for (std::size_t i = 0; i < kTaskCount; ++i) {
    if (group_of[i] < 0) {
      n.error("groups", std::string("task '") + kTaskNames[i] + "' is in no group (expected every task in one)");
      return;
    }
  }
  const int main_group = group_of[static_cast<std::size_t>(TaskId::kEstimate)];
  for (std::size_t i = 0; i < kTaskCount; ++i) {
    if (i == static_cast<std::size_t>(TaskId::kCameraRx) || group_of[i] == main_group) continue;
    items[static_cast<std::size_t>(group_of[i])].error(
        "tasks", std::string("task '") + kTaskNames[i] +
                     "' must be in the group of estimate (only camera_rx may run in a group of its own: the other "
                     "tasks share the estimator's state)");
    return;
  }
  for (std::size_t g = 0; g < c.groups.size(); ++g) {
    bool empty = true;
    for (bool t : c.groups[g].tasks) empty = empty && !t;
    if (empty) {
      items[g].error("tasks", "expected at least one task");
      return;
    }
  }
  c.main_group = static_cast<std::size_t>(main_group);
}

void read_executive(ConfigNode n, FswConfig& c) {
  const double minor_ms = n.number("minor_frame_ms", 0.1, 1000.0);
  c.executive.minor_frame = ms(minor_ms);
  c.executive.minor_frames_per_major =
      static_cast<std::uint32_t>(n.integer("minor_frames_per_major", 1, exec::kMaxMinorFramesPerMajor));
  ConfigNode tasks = n.section("tasks");
  for (std::size_t i = 0; i < kTaskCount; ++i) {
    ConfigNode t = tasks.section(kTaskNames[i]);
    exec::TaskSpec& spec = c.tasks[i];
    spec.name = kTaskNames[i];
    spec.divisor = static_cast<std::uint32_t>(t.integer("divisor", 1, c.executive.minor_frames_per_major));
    spec.offset = static_cast<std::uint32_t>(t.integer("offset", 0, spec.divisor - 1));
    if (c.executive.minor_frames_per_major % spec.divisor != 0) {
      t.error("divisor", "expected a divisor of minor_frames_per_major (" +
                             std::to_string(c.executive.minor_frames_per_major) + ")");
    }
    spec.budget = Duration::microseconds(t.integer("budget_us", 1, static_cast<std::int64_t>(minor_ms * 1000.0)));
    spec.order = static_cast<std::int32_t>(t.integer("order", -1000, 1000));
    t.finish();
  }
  tasks.finish();
  read_groups(n, c);
  n.finish();
}

void read_mavlink(ConfigNode n, MavlinkSettings& m) {
  m.enabled = n.is_map();
  if (!m.enabled) return;
  m.destination = n.text("destination");
  m.system_id = static_cast<std::uint8_t>(n.integer_or("system_id", m.system_id, 1, 255));
  m.component_id = static_cast<std::uint8_t>(n.integer_or("component_id", m.component_id, 1, 255));
  n.finish();
}

void read_telemetry(ConfigNode n, FswConfig& c) {
  c.telemetry.destination = n.text("destination");
  read_mavlink(n.optional_section("mavlink"), c.telemetry.mavlink);
  c.telemetry.pose_rate_hz = n.number("pose_rate_hz", 0.01, 1000.0);
  // The pose rate must be the telemetry task's rate divided by a whole number.
  const exec::TaskSpec& t = c.tasks[static_cast<std::size_t>(TaskId::kTelemetry)];
  const double task_hz = 1.0 / (c.executive.minor_frame.seconds_f() * t.divisor);
  const double ratio = task_hz / c.telemetry.pose_rate_hz;
  if (ratio < 1.0 - 1e-9 || std::abs(ratio - std::round(ratio)) > 1e-6) {
    n.error("pose_rate_hz", "expected the telemetry task's rate (" + std::to_string(task_hz) +
                                " Hz) divided by a whole number");
  }
  n.finish();
}

void read_heartbeat(ConfigNode n, FswConfig& c) {
  c.heartbeat.enabled = n.boolean("enabled");
  c.heartbeat.chip = n.text_or("chip", "gpiochip0");
  c.heartbeat.line = static_cast<std::uint32_t>(n.integer_or("line", 0, 0, 1023));
  n.finish();
}

void read_realtime(ConfigNode n, FswConfig& c) {
  c.realtime.lock_memory = n.boolean_or("lock_memory", false);
  c.realtime.prefault_stack_bytes = static_cast<std::size_t>(n.integer_or("prefault_stack_kib", 0, 0, 65536)) * 1024U;
  c.realtime.fifo_priority = static_cast<int>(n.integer_or("fifo_priority", 0, 0, 99));
  c.realtime.cpu = static_cast<int>(n.integer_or("cpu", -1, -1, 1023));
  n.finish();
}

void read_integrity(ConfigNode n, FswConfig& c) {
  integrity::IntegrityConfig& i = c.integrity;
  i.enabled = n.boolean_or("enabled", i.enabled);
  i.policy = static_cast<integrity::ResetPolicy>(
      n.choice_or("policy", static_cast<int>(i.policy), {"report_only", "reinitialise", "dead_reckoning"}));
  i.nis.window = static_cast<int>(n.integer_or("nis_window", i.nis.window, 1, integrity::kMaxNisWindow));
  i.nis.min_blocks = static_cast<int>(n.integer_or("nis_min_blocks", i.nis.min_blocks, 1, 1'000'000));
  i.nis.confidence = n.number_or("nis_confidence", i.nis.confidence, 0.5, 1.0 - 1e-12);
  i.nis.tolerance = n.number_or("nis_tolerance", i.nis.tolerance, 1.0, 1e6);
  i.nis.gated_nis_per_dof = n.number_or("gated_nis_per_dof", i.nis.gated_nis_per_dof, 0.0, 1e6);
  i.max_position_m = n.number_or("max_position_m", i.max_position_m, 1e-3, 1e9);
  i.max_speed_mps = n.number_or("max_speed_mps", i.max_speed_mps, 1e-3, 1e4);
  i.quaternion_norm_tolerance = n.number_or("quaternion_norm_tolerance", i.quaternion_norm_tolerance, 1e-12, 0.5);
  i.max_position_sigma_m = n.number_or("max_position_sigma_m", i.max_position_sigma_m, 1e-3, 1e9);
  i.psd_check_period_s = n.number_or("psd_check_period_s", i.psd_check_period_s, 1e-3, 3600.0);
  i.snapshot_period_s = n.number_or("snapshot_period_s", i.snapshot_period_s, 1e-3, 3600.0);
  i.reset_inflation = n.number_or("reset_inflation", i.reset_inflation, 1.0, 1e6);
  i.reset_min_position_sigma_m = n.number_or("reset_min_position_sigma_m", i.reset_min_position_sigma_m, 0.0, 1e6);
  i.reset_min_attitude_sigma_rad = n.number_or("reset_min_attitude_sigma_rad", i.reset_min_attitude_sigma_rad, 0.0, 3.2);
  i.min_reset_interval_s = n.number_or("min_reset_interval_s", i.min_reset_interval_s, 0.0, 3600.0);
  i.dead_reckoning_s = n.number_or("dead_reckoning_s", i.dead_reckoning_s, 0.0, 3600.0);
  integrity::InputGateConfig& g = c.input_gate;
  g.max_gyro_rate_radps = n.number_or("max_gyro_rate_radps", g.max_gyro_rate_radps, 1e-3, 1e4);
  g.max_wheel_speed_mps = n.number_or("max_wheel_speed_mps", g.max_wheel_speed_mps, 1e-3, 1e4);
  g.rebase_after = static_cast<std::uint32_t>(n.integer_or("wheel_rebase_after", g.rebase_after, 1, 1000));
  g.max_time_ahead_s = n.number_or("max_sample_time_ahead_s", g.max_time_ahead_s, 0.0, 1.0);
  g.max_reorder_s = n.number_or("max_sample_reorder_s", g.max_reorder_s, 0.0, 1.0);
  n.finish();
}

bool read_all(ConfigFile& file, FswConfig& out, std::string& error) {
  out = FswConfig{};
  out.file = file.filename();
  if (file.ok()) {
    ConfigNode root = file.root();
    const std::string format = root.text("format");
    if (file.ok() && format != "cairn-fsw-config") root.error("format", "expected 'cairn-fsw-config'");
    (void)root.integer("version", 1, 1);
    read_rover(root.section("rover"), out);
    read_gyro(root.section("gyro"), out);
    ConfigNode accel = root.optional_section("accelerometer");
    out.can.accelerometer = accel.boolean_or("enabled", false);
    accel.finish();
    read_can(root.section("can"), out);
    read_camera(root.section("camera"), out);
    read_features(root.optional_section("features"), out);
    read_estimator(root.section("estimator"), out);
    read_executive(root.section("executive"), out);
    read_telemetry(root.section("telemetry"), out);
    read_heartbeat(root.optional_section("heartbeat"), out);
    read_realtime(root.optional_section("realtime"), out);
    read_integrity(root.optional_section("integrity"), out);
    root.finish();
  }
  if (!file.ok()) {
    error = file.error();
    return false;
  }
  out.estimator.simd = out.features.simd;  // one kernel choice for the front end and relocalisation
  out.executive.heartbeat_enabled = out.heartbeat.enabled;
  out.executive.heartbeat_line = 0;  // the single output line requested from the chip
  return true;
}

}  // namespace

bool apply_recording_calibration(const std::string& recording_yaml, FswConfig& config, bool& applied,
                                 std::string& error) {
  applied = false;
  ConfigFile file(recording_yaml);
  if (file.ok()) {
    ConfigNode root = file.root();
    ConfigNode cameras = root.optional_section("cameras");
    if (!cameras.has("camera0")) return true;
    ConfigNode cam = cameras.section("camera0");
    const std::vector<double> size = cam.numbers("image_size", 2, 1, 1e5);
    if (file.ok() && (size[0] != config.camera.width || size[1] != config.camera.height)) {
      cam.error("image_size", "expected the configuration's camera size " + std::to_string(config.camera.width) + " x " +
                                  std::to_string(config.camera.height));
    }
    read_lens(cam.section("lens"), config);
    const std::vector<double> t = cam.numbers("T_body_camera", 16, -1e3, 1e3);
    std::array<double, 16> m{};
    for (std::size_t i = 0; i < 16 && i < t.size(); ++i) m[i] = t[i];
    if (file.ok() && !pose_from_matrix(m, config.camera.eta_body_camera)) {
      cam.error("T_body_camera", "expected a rigid transform: an orthonormal rotation (determinant +1) and last row 0 0 0 1");
    }
  }
  if (!file.ok()) {
    error = file.error();
    return false;
  }
  applied = true;
  return true;
}

bool pose_from_matrix(const std::array<double, 16>& t, PointQuaternion& out) noexcept {
  Eigen::Matrix3d r;
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) r(i, j) = t[static_cast<std::size_t>(4 * i + j)];
  }
  if ((r * r.transpose() - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() > 1e-6) return false;
  if (std::abs(r.determinant() - 1.0) > 1e-6) return false;
  if (t[12] != 0.0 || t[13] != 0.0 || t[14] != 0.0 || t[15] != 1.0) return false;
  const Eigen::Quaterniond q(r);
  out.t = Eigen::Vector3d(t[3], t[7], t[11]);
  out.q = Eigen::Vector4d(q.w(), q.x(), q.y(), q.z());
  if (out.q[0] < 0.0) out.q = -out.q;  // one of the two signs, for a stable printout
  out.q.normalize();
  return true;
}

bool load_fsw_config(const std::string& filename, FswConfig& out, std::string& error) {
  ConfigFile file(filename);
  return read_all(file, out, error);
}

bool parse_fsw_config(std::string_view text, const std::string& filename, FswConfig& out, std::string& error) {
  ConfigFile file = ConfigFile::from_string(text, filename);
  return read_all(file, out, error);
}

}  // namespace cairn::app
