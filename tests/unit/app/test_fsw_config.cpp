// Specification of cairn-fsw's typed configuration: the default rover loads with the values the simulator
// shares, and every kind of mistake names its file, line and key.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "cairn/app/fsw_config.hpp"
#include "cairn/app/group_plan.hpp"
#include "cairn/test/shared_data.hpp"

namespace cairn::app {
namespace {

std::string rover_yaml() {
  std::ifstream in(test::source_dir() / "config" / "rover.yaml");
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

// The default configuration with the first occurrence of `from` replaced by `to`.
std::string edited(const std::string& from, const std::string& to) {
  std::string text = rover_yaml();
  const auto at = text.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  if (at != std::string::npos) text.replace(at, from.size(), to);
  return text;
}

std::string error_of(const std::string& text) {
  FswConfig c;
  std::string error;
  EXPECT_FALSE(parse_fsw_config(text, "/cfg/rover.yaml", c, error));
  return error;
}

TEST(FswConfig, TheDefaultRoverLoadsWithTheSimulatorsGeometryAndSensors) {
  FswConfig c;
  std::string error;
  const std::string file = (test::source_dir() / "config" / "rover.yaml").string();
  ASSERT_TRUE(load_fsw_config(file, c, error)) << error;
  EXPECT_EQ(c.odometry.wheels.wheel_radius_m, 0.15);
  EXPECT_EQ(c.odometry.wheels.track_width_m, 0.60);
  EXPECT_EQ(c.odometry.wheels.ticks_per_revolution, 4096.0);
  EXPECT_EQ(c.estimator.noise.gyro_noise_density, 1.7e-4);
  EXPECT_EQ(c.estimator.noise.gyro_bias_random_walk, 2e-5);
  EXPECT_TRUE(c.odometry.use_gyro);
  EXPECT_EQ(c.can.dbc_path, (test::source_dir() / "config" / "rover.dbc").lexically_normal().string());
  EXPECT_EQ(c.camera.driver, CameraDriver::kV4l2);
  EXPECT_EQ(c.camera.width, 640);
  EXPECT_EQ(c.camera.height, 480);
  EXPECT_EQ(c.camera.lens.kind, vision::LensKind::kPinholeRadTan);
  EXPECT_EQ(c.camera.lens.fx, 400.0);
  EXPECT_EQ(c.camera.lens.cy, 239.5);
  EXPECT_EQ(c.camera.lens.distortion, (std::array<double, 5>{}));
  EXPECT_EQ(c.executive.minor_frame, Duration::milliseconds(10));
  EXPECT_EQ(c.tasks[static_cast<std::size_t>(TaskId::kHealth)].divisor, 100u);  // 1 Hz
  EXPECT_EQ(c.telemetry.destination, "127.0.0.1:5600");
  EXPECT_EQ(c.estimator.estimator.robot_dim, estimation::kRoverDim);
  EXPECT_EQ(c.estimator.estimator.x0[3], 1.0);
}

TEST(FswConfig, TheCameraExtrinsicIsThe4x4OfTheConfigurationAsAPointQuaternion) {
  FswConfig c;
  std::string error;
  ASSERT_TRUE(parse_fsw_config(rover_yaml(), "/cfg/rover.yaml", c, error)) << error;
  const PointQuaternion& e = c.camera.eta_body_camera;
  EXPECT_NEAR(e.t.x(), 0.30, 1e-12);
  EXPECT_NEAR(e.t.z(), 0.85, 1e-12);
  // The optical axis (camera z) looks forward and 20 degrees down in the body; camera x (right) is body -y.
  const Eigen::Vector3d axis = e.rotation() * Eigen::Vector3d::UnitZ();
  EXPECT_NEAR(axis.x(), std::cos(20.0 * M_PI / 180.0), 1e-6);
  EXPECT_NEAR(axis.z(), -std::sin(20.0 * M_PI / 180.0), 1e-6);
  const Eigen::Vector3d right = e.rotation() * Eigen::Vector3d::UnitX();
  EXPECT_NEAR(right.y(), -1.0, 1e-9);
  // A point 1 m ahead of the camera lands where the matrix puts it.
  const Eigen::Vector3d p = e.transop(Eigen::Vector3d(0, 0, 1));
  EXPECT_NEAR(p.x(), 0.30 + 0.9396926, 1e-7);
  EXPECT_NEAR(p.z(), 0.85 - 0.3420201, 1e-7);
}

TEST(FswConfig, TheFeaturesSimdKeyChoosesTheVectorOrTheScalarKernels) {
  FswConfig c;
  std::string error;
  ASSERT_TRUE(parse_fsw_config(rover_yaml(), "/cfg/rover.yaml", c, error)) << error;
  EXPECT_EQ(c.features.simd, vision::SimdMode::kAuto);
  const std::string line = "  simd: auto";
  ASSERT_TRUE(parse_fsw_config(edited(line, "  simd: scalar"), "/cfg/rover.yaml", c, error)) << error;
  EXPECT_EQ(c.features.simd, vision::SimdMode::kScalar);
  const std::string e = error_of(edited(line, "  simd: avx512"));
  EXPECT_NE(e.find("simd"), std::string::npos) << e;
  EXPECT_NE(e.find("scalar"), std::string::npos) << e;
  EXPECT_NE(e.find("sse2"), std::string::npos) << e;
}

TEST(FswConfig, MaxPointUpdatesCapsThePointMeasurementsPerFrameWithinTheUpdatesRows) {
  FswConfig c;
  std::string error;
  ASSERT_TRUE(parse_fsw_config(rover_yaml(), "/cfg/rover.yaml", c, error)) << error;
  EXPECT_EQ(c.estimator.max_point_updates, slam::RoverSlamConfig{}.max_point_updates);  // absent: the built-in value
  const std::string line = "  max_landmarks:";
  ASSERT_TRUE(parse_fsw_config(edited(line, "  max_point_updates: 30\n  max_landmarks:"), "/cfg/rover.yaml", c, error))
      << error;
  EXPECT_EQ(c.estimator.max_point_updates, 30);
  const std::string e = error_of(edited(line, "  max_point_updates: 129\n  max_landmarks:"));  // 2 rows each, 256
  EXPECT_NE(e.find("max_point_updates"), std::string::npos) << e;
}

TEST(FswConfig, TheFeaturesSimdKeyNamesTheSse2TableOnX86AndIsRefusedElsewhere) {
  FswConfig c;
  std::string error;
  const std::string text = edited("  simd: auto", "  simd: sse2");
#if defined(__x86_64__)
  ASSERT_TRUE(parse_fsw_config(text, "/cfg/rover.yaml", c, error)) << error;
  EXPECT_EQ(c.features.simd, vision::SimdMode::kSse2);
#else
  const std::string e = error_of(text);
  EXPECT_NE(e.find("sse2"), std::string::npos) << e;
#endif
}

TEST(FswConfig, AnOutOfRangeValueNamesItsLineKeyAndRange) {
  EXPECT_EQ(error_of(edited("wheel_radius_m: 0.15", "wheel_radius_m: 0")),
            "/cfg/rover.yaml:8: rover.wheel_radius_m: expected a number in [0.01, 5], got 0");
}

TEST(FswConfig, AnUnknownKeyIsAnErrorAtItsLine) {
  const std::string e = error_of(edited("  rate_hz: 15", "  rate_hz: 15\n  frame_rate: 15"));
  EXPECT_NE(e.find("camera.frame_rate: unknown key"), std::string::npos) << e;
  EXPECT_EQ(e.rfind("/cfg/rover.yaml:", 0), 0u) << e;
}

TEST(FswConfig, CanMessagesNameTheDbcMessagesTheFlightKeeps) {
  FswConfig c;
  std::string error;
  ASSERT_TRUE(parse_fsw_config(rover_yaml(), "/cfg/rover.yaml", c, error)) << error;
  EXPECT_EQ(c.can.messages,
            (std::vector<std::string>{"GYRO_RATES", "ACCELERATION", "WHEEL_ENCODERS", "BODY_VELOCITY", "ACKERMANN"}));
  const std::string line = "  messages: [GYRO_RATES, ACCELERATION, WHEEL_ENCODERS, BODY_VELOCITY, ACKERMANN]";
  ASSERT_TRUE(parse_fsw_config(edited(line, ""), "/cfg/rover.yaml", c, error)) << error;
  EXPECT_TRUE(c.can.messages.empty()) << "absent: every message of the DBC is kept";
  const std::string e = error_of(edited(line, "  messages: WHEEL_ENCODERS"));
  EXPECT_NE(e.find("can.messages: expected a sequence of names"), std::string::npos) << e;
  const std::string nested = error_of(edited(line, "  messages: [GYRO_RATES, [WHEEL_ENCODERS]]"));
  EXPECT_NE(nested.find("can.messages[1]: expected a name"), std::string::npos) << nested;
}

TEST(FswConfig, TheMavlinkSectionTurnsTheOutputOnWithItsDestinationAndIds) {
  FswConfig c;
  std::string error;
  ASSERT_TRUE(parse_fsw_config(rover_yaml(), "/cfg/rover.yaml", c, error)) << error;
  EXPECT_FALSE(c.telemetry.mavlink.enabled) << "absent: no MAVLink output";
  const std::string line = "  pose_rate_hz: 10";
  ASSERT_TRUE(parse_fsw_config(edited(line, line + "\n  mavlink: {destination: \"10.0.0.2:14550\", system_id: 3}"),
                               "/cfg/rover.yaml", c, error))
      << error;
  EXPECT_TRUE(c.telemetry.mavlink.enabled);
  EXPECT_EQ(c.telemetry.mavlink.destination, "10.0.0.2:14550");
  EXPECT_EQ(c.telemetry.mavlink.system_id, 3);
  EXPECT_EQ(c.telemetry.mavlink.component_id, 197) << "default: MAV_COMP_ID_VISUAL_INERTIAL_ODOMETRY";
  const std::string zero = error_of(edited(line, line + "\n  mavlink: {destination: \"10.0.0.2:14550\", system_id: 0}"));
  // The inserted mavlink line follows the pose_rate_hz line (1-based line numbers).
  const std::string yaml = rover_yaml();
  const auto mavlink_line = std::count(yaml.begin(), yaml.begin() + static_cast<std::ptrdiff_t>(yaml.find(line)), '\n') + 2;
  std::string expected = std::to_string(mavlink_line);
  expected.append(": telemetry.mavlink.system_id: expected an integer in [1, 255], got 0");
  EXPECT_NE(zero.find(expected), std::string::npos) << zero;
  const std::string missing = error_of(edited(line, line + "\n  mavlink: {component_id: 1}"));
  EXPECT_NE(missing.find("telemetry.mavlink: missing key 'destination'"), std::string::npos) << missing;
  const std::string unknown = error_of(edited(line, line + "\n  mavlink: {destination: \"10.0.0.2:1\", sysid: 1}"));
  EXPECT_NE(unknown.find("telemetry.mavlink.sysid: unknown key"), std::string::npos) << unknown;
}

TEST(FswConfig, DistortionCoefficientsMustMatchTheirModel) {
  EXPECT_NE(error_of(edited("distortion_model: none      # none", "distortion_model: radtan      # none"))
                .find("camera.lens.distortion: expected 4 or 5 coefficients k1, k2, p1, p2[, k3], got 0"),
            std::string::npos);
  EXPECT_NE(error_of(edited("distortion_model: none      # none", "distortion_model: equidistant      # none"))
                .find("camera.lens.distortion_model: distortion_model equidistant needs lens model equidistant"),
            std::string::npos);
}

TEST(FswConfig, AnEquidistantLensTakesFourCoefficients) {
  std::string text = edited("model: pinhole", "model: equidistant");
  text.replace(text.find("distortion_model: none"), 22, "distortion_model: equidistant");
  text.replace(text.find("distortion: []"), 14, "distortion: [0.1, -0.01, 0.001, 0]");
  FswConfig c;
  std::string error;
  ASSERT_TRUE(parse_fsw_config(text, "/cfg/rover.yaml", c, error)) << error;
  EXPECT_EQ(c.camera.lens.kind, vision::LensKind::kKannalaBrandt);
  EXPECT_EQ(c.camera.lens.distortion[0], 0.1);
  EXPECT_EQ(c.camera.lens.distortion[2], 0.001);
}

TEST(FswConfig, APinholeLensTakesTwoRadialTermsOnPixelOffsets) {
  std::string text = edited("distortion_model: none      # none", "distortion_model: radial-pixel      # none");
  text.replace(text.find("distortion: []"), 14, "distortion: [-1.6774e-06, 2.5847e-12]");
  FswConfig c;
  std::string error;
  ASSERT_TRUE(parse_fsw_config(text, "/cfg/rover.yaml", c, error)) << error;
  EXPECT_EQ(c.camera.lens.kind, vision::LensKind::kPinholeRadialPixel);
  EXPECT_EQ(c.camera.lens.distortion[0], -1.6774e-06);
  EXPECT_EQ(c.camera.lens.distortion[1], 2.5847e-12);
  text.replace(text.find("distortion: [-1.6774e-06, 2.5847e-12]"), 38, "distortion: [-1.6774e-06, 2.5847e-12, 0]");
  EXPECT_FALSE(parse_fsw_config(text, "/cfg/rover.yaml", c, error));
  EXPECT_NE(error.find("expected 2 coefficients k1 [1/px^2], k2 [1/px^4], got 3"), std::string::npos) << error;
}

TEST(FswConfig, AnExtrinsicThatIsNoRigidTransformIsRefused) {
  const std::string e = error_of(edited("T_body_camera: [ 0.0, -0.3420201", "T_body_camera: [ 0.5, -0.3420201"));
  EXPECT_NE(e.find("camera.T_body_camera: expected a rigid transform"), std::string::npos) << e;
}

TEST(FswConfig, AGyroMountingThatIsNoRotationIsRefused) {
  const std::string e = error_of(edited("body_from_sensor: [1, 0, 0,", "body_from_sensor: [-1, 0, 0,"));
  EXPECT_NE(e.find("gyro.body_from_sensor: expected a rotation matrix"), std::string::npos) << e;
}

TEST(FswConfig, ScheduleMistakesAreRefused) {
  EXPECT_NE(error_of(edited("camera_rx: {divisor: 2,", "camera_rx: {divisor: 3,"))
                .find("executive.tasks.camera_rx.divisor: expected a divisor of minor_frames_per_major (100)"),
            std::string::npos);
  EXPECT_NE(error_of(edited("estimate:  {divisor: 2,   offset: 1", "estimate:  {divisor: 2,   offset: 2"))
                .find("executive.tasks.estimate.offset: expected an integer in [0, 1], got 2"),
            std::string::npos);
  EXPECT_NE(error_of(edited("health:    {divisor: 100, offset: 2, budget_us: 500,  order: 4}", "health: {}"))
                .find("executive.tasks.health: missing key 'divisor'"),
            std::string::npos);
  EXPECT_NE(error_of(edited("pose_rate_hz: 10", "pose_rate_hz: 7"))
                .find("telemetry.pose_rate_hz: expected the telemetry task's rate"),
            std::string::npos);
}

TEST(FswConfig, TheDefaultRoverRunsTheVisionFrontEndInAGroupOfItsOwn) {
  FswConfig c;
  std::string error;
  ASSERT_TRUE(parse_fsw_config(rover_yaml(), "/cfg/rover.yaml", c, error)) << error;
  ASSERT_EQ(c.groups.size(), 2u);
  EXPECT_EQ(c.groups[0].name, "vision");
  EXPECT_EQ(c.groups[0].core, 2);
  EXPECT_TRUE(c.groups[0].tasks[static_cast<std::size_t>(TaskId::kCameraRx)]);
  EXPECT_FALSE(c.groups[0].tasks[static_cast<std::size_t>(TaskId::kEstimate)]);
  EXPECT_EQ(c.main_group, 1u);
  EXPECT_EQ(c.groups[1].core, 1);
  // Without `groups`, one group holds every task: the single executive.
  const std::string text = rover_yaml();
  const auto at = text.find("  groups:\n");
  const auto end = text.find("\n\n", at);
  ASSERT_NE(at, std::string::npos);
  ASSERT_TRUE(parse_fsw_config(text.substr(0, at) + text.substr(end + 1), "/cfg/rover.yaml", c, error)) << error;
  ASSERT_EQ(c.groups.size(), 1u);
  EXPECT_EQ(c.main_group, 0u);
  for (bool t : c.groups[0].tasks) EXPECT_TRUE(t);
}

TEST(FswConfig, RateGroupMistakesAreRefusedAtTheirLineAndKey) {
  const std::string vision = "    - {name: vision, core: 2, tasks: [camera_rx]}";
  // The vision group's line in the committed file.
  const std::string text = rover_yaml();
  const auto vision_at = text.find(vision);
  ASSERT_NE(vision_at, std::string::npos);
  const auto line_number = 1 + std::count(text.begin(), text.begin() + static_cast<std::ptrdiff_t>(vision_at), '\n');
  std::string line = ":";
  line.append(std::to_string(line_number)).append(": ");
  EXPECT_NE(error_of(edited(vision, "    - {name: vision, core: 2, tasks: [camera_rx, lidar]}"))
                .find(line + "executive.groups[0].tasks: unknown task 'lidar'"),
            std::string::npos)
      << error_of(edited(vision, "    - {name: vision, core: 2, tasks: [camera_rx, lidar]}"));
  EXPECT_NE(error_of(edited(vision, "    - {name: vision, core: 2, tasks: [camera_rx, health]}"))
                .find("executive.groups[1].tasks: task 'health' is already in group 'vision'"),
            std::string::npos);
  EXPECT_NE(error_of(edited(vision, "    - {name: vision, core: 2, tasks: [camera_rx, telemetry]}"))
                .find("task 'telemetry' is already in group 'vision'"),
            std::string::npos);
  EXPECT_NE(error_of(edited("tasks: [can_rx, estimate, telemetry, health]", "tasks: [estimate, telemetry, health]"))
                .find("executive.groups: task 'can_rx' is in no group"),
            std::string::npos);
  EXPECT_NE(error_of(edited("tasks: [camera_rx]", "tasks: [camera_rx, can_rx]}\n    - {name: other, tasks: []"))
                .find("already in group"),
            std::string::npos);
  EXPECT_NE(error_of(edited(vision, "    - {name: vision, core: 2, tasks: [camera_rx], cpu: 3}"))
                .find(line + "executive.groups[0].cpu: unknown key"),
            std::string::npos)
      << error_of(edited(vision, "    - {name: vision, core: 2, tasks: [camera_rx], cpu: 3}"));
  EXPECT_NE(error_of(edited(vision, "    - {name: vision, core: -2, tasks: [camera_rx]}"))
                .find("executive.groups[0].core: expected an integer in [-1, 1023], got -2"),
            std::string::npos);
  // A task other than camera_rx apart from estimate would share the estimator's state across threads.
  EXPECT_NE(error_of(edited("    - {name: main,   core: 1, tasks: [can_rx, estimate, telemetry, health]}",
                            "    - {name: main,   core: 1, tasks: [estimate, telemetry, health]}\n"
                            "    - {name: bus, core: 3, tasks: [can_rx]}"))
                .find("executive.groups[2].tasks: task 'can_rx' must be in the group of estimate"),
            std::string::npos);
}

TEST(GroupPlan, TheGroupsGetThreadsOnlyInWallTimeAndOnCoresThisProcessHasElseOneThreadOnTheFallbackCore) {
  FswConfig c;
  std::string error;
  ASSERT_TRUE(parse_fsw_config(rover_yaml(), "/cfg/rover.yaml", c, error)) << error;
  c.realtime.cpu = 0;
  c.realtime.fifo_priority = 80;
  // Logical time (fast replay): one thread, no note.
  GroupPlan plan = plan_groups(c, false);
  EXPECT_EQ(plan.mode, exec::GroupMode::kOneThread);
  EXPECT_EQ(plan.main_cpu, 0);
  EXPECT_TRUE(plan.note.empty());
  // Two groups on one core: one thread on realtime.cpu, with a note that says why.
  c.groups[0].core = 1;
  c.groups[1].core = 1;
  plan = plan_groups(c, true);
  EXPECT_EQ(plan.mode, exec::GroupMode::kOneThread);
  EXPECT_EQ(plan.main_cpu, 0);
  EXPECT_NE(plan.note.find("'vision' and 'main' are both on CPU 1"), std::string::npos) << plan.note;
  // A core the machine does not have.
  c.groups[0].core = 1023;
  plan = plan_groups(c, true);
  EXPECT_EQ(plan.mode, exec::GroupMode::kOneThread);
  EXPECT_NE(plan.note.find("CPU 1023, which this process cannot use"), std::string::npos) << plan.note;
  // No core and no fallback core.
  c.groups[0].core = -1;
  c.realtime.cpu = -1;
  plan = plan_groups(c, true);
  EXPECT_EQ(plan.mode, exec::GroupMode::kOneThread);
  EXPECT_NE(plan.note.find("has no core and realtime.cpu is -1"), std::string::npos) << plan.note;
  // Two cores this process may use: a thread each, the main thread on the main group's core.
  if (!exec::cpu_available(0) || !exec::cpu_available(1)) GTEST_SKIP() << "this process has fewer than two CPUs";
  c.realtime.cpu = 1;
  c.groups[0].core = 0;
  c.groups[1].core = -1;  // the fallback core, realtime.cpu
  plan = plan_groups(c, true);
  EXPECT_EQ(plan.mode, exec::GroupMode::kThreads);
  EXPECT_EQ(plan.cpu[0], 0);
  EXPECT_EQ(plan.cpu[1], 1);
  EXPECT_EQ(plan.main_cpu, 1);
  EXPECT_EQ(plan.fifo_priority, 80);
  EXPECT_TRUE(plan.note.empty());
}

TEST(FswConfig, AnUnknownDriverNamesTheChoices) {
  EXPECT_NE(error_of(edited("driver: v4l2", "driver: usb")).find("camera.driver: expected one of {v4l2, aravis, replay}, got 'usb'"),
            std::string::npos);
}

TEST(FswConfig, AMissingSectionOrFileIsReported) {
  std::string text = rover_yaml();
  const auto at = text.find("telemetry:\n");
  text.replace(at, 10, "telemetri:");
  EXPECT_NE(error_of(text).find("missing key 'telemetry'"), std::string::npos);
  FswConfig c;
  std::string error;
  EXPECT_FALSE(load_fsw_config("/nonexistent/rover.yaml", c, error));
  EXPECT_EQ(error, "/nonexistent/rover.yaml: cannot read the configuration file (no such file)");
}

}  // namespace
}  // namespace cairn::app

namespace cairn::app {
namespace {

TEST(FswConfig, TheIntegrityAndSilenceKeysAreReadAndCheckedAtTheirLines) {
  FswConfig c;
  std::string error;
  ASSERT_TRUE(load_fsw_config((test::source_dir() / "config" / "rover.yaml").string(), c, error)) << error;
  EXPECT_EQ(c.integrity.policy, integrity::ResetPolicy::kReinitialise);
  EXPECT_EQ(c.integrity.nis.window, 30);
  EXPECT_EQ(c.integrity.nis.tolerance, 2.5);
  EXPECT_EQ(c.input_gate.max_gyro_rate_radps, 3.3);
  EXPECT_EQ(c.estimator.noise.silence_propagation_s, 2.0);
  EXPECT_EQ(c.estimator.noise.silence_speed_sigma, 0.1);
  const std::string policy = error_of(edited("  policy: reinitialise", "  policy: panic"));
  EXPECT_NE(policy.find("integrity.policy: expected one of {report_only, reinitialise, dead_reckoning}, got 'panic'"),
            std::string::npos)
      << policy;
  const std::string window = error_of(edited("  nis_window: 30", "  nis_window: 500"));
  EXPECT_NE(window.find("integrity.nis_window: expected an integer in [1, 128], got 500"), std::string::npos) << window;
  const std::string silence = error_of(edited("  silence_propagation_ms: 2000", "  silence_propagation_ms: -1"));
  EXPECT_NE(silence.find("rover.silence_propagation_ms"), std::string::npos) << silence;
}

TEST(FswConfig, LostModeAndTrackBeforeIntegrateAreConfigurable) {
  FswConfig c;
  std::string error;
  ASSERT_TRUE(load_fsw_config((test::source_dir() / "config" / "rover.yaml").string(), c, error)) << error;
  const slam::RoverSlamConfig defaults{};
  EXPECT_EQ(c.estimator.lost_min_matches, defaults.lost_min_matches);  // the file states the built-in defaults
  EXPECT_EQ(c.estimator.lost_after_frames, defaults.lost_after_frames);
  EXPECT_EQ(c.estimator.lost_reinitialise, defaults.lost_reinitialise);
  EXPECT_EQ(c.estimator.tbi_frames, 0);
  std::string text = edited("    reinitialise: false", "    reinitialise: true");
  text.replace(text.find("    frames: 0 "), 13, "    frames: 3");
  ASSERT_TRUE(parse_fsw_config(text, "/cfg/rover.yaml", c, error)) << error;
  EXPECT_TRUE(c.estimator.lost_reinitialise);
  EXPECT_EQ(c.estimator.tbi_frames, 3);
  const std::string bad = error_of(edited("    after_frames: 5", "    after_frames: 0"));
  EXPECT_NE(bad.find("estimator.lost.after_frames: expected an integer in [1, 100000], got 0"), std::string::npos) << bad;
  const std::string unknown = error_of(edited("    max_misses: 2", "    max_misses: 2\n    min_frames: 1"));
  EXPECT_NE(unknown.find("estimator.track_before_integrate.min_frames: unknown key"), std::string::npos) << unknown;
}

TEST(FswConfig, RelocalisationIsConfigurableAndItsBoundsAreChecked) {
  FswConfig c;
  std::string error;
  ASSERT_TRUE(load_fsw_config((test::source_dir() / "config" / "rover.yaml").string(), c, error)) << error;
  const slam::RoverSlamConfig d{};
  // The file states the built-in defaults.
  EXPECT_EQ(c.estimator.lost_relocalise, d.lost_relocalise);
  EXPECT_EQ(c.estimator.lost_recover_min_matches, d.lost_recover_min_matches);
  EXPECT_EQ(c.estimator.lost_reloc_max_depth_ratio, d.lost_reloc_max_depth_ratio);
  EXPECT_EQ(c.estimator.relocalisation.max_distance, d.relocalisation.max_distance);
  EXPECT_EQ(c.estimator.relocalisation.ratio, d.relocalisation.ratio);
  EXPECT_EQ(c.estimator.relocalisation.max_hypotheses, d.relocalisation.max_hypotheses);
  EXPECT_EQ(c.estimator.relocalisation.threshold_px, d.relocalisation.threshold_px);
  EXPECT_EQ(c.estimator.relocalisation.min_inliers, d.relocalisation.min_inliers);
  std::string text = edited("    relocalise: true ", "    relocalise: false ");
  text.replace(text.find("      min_inliers: 12"), 21, "      min_inliers: 20");
  ASSERT_TRUE(parse_fsw_config(text, "/cfg/rover.yaml", c, error)) << error;
  EXPECT_FALSE(c.estimator.lost_relocalise);
  EXPECT_EQ(c.estimator.relocalisation.min_inliers, 20);
  const std::string few = error_of(edited("      min_inliers: 12", "      min_inliers: 3"));
  EXPECT_NE(few.find("estimator.lost.relocalisation.min_inliers: expected an integer in [4, 1000], got 3"),
            std::string::npos)
      << few;
  const std::string unknown = error_of(edited("      threshold_px: 4.0", "      threshold_px: 4.0\n      seed: 1"));
  EXPECT_NE(unknown.find("estimator.lost.relocalisation.seed: unknown key"), std::string::npos) << unknown;
}

// A recording.yaml with the given lens block under cameras.camera0 (the keys cairn-sim and cairn-convert write).
std::string write_recording_yaml(const std::string& name, const std::string& camera0) {
  const std::filesystem::path dir = std::filesystem::temp_directory_path() / ("cairn_calib_" + name);
  std::filesystem::create_directories(dir);
  std::ofstream(dir / "recording.yaml") << "format: cairn-recording\nversion: 1\n" << camera0;
  return (dir / "recording.yaml").string();
}

const char* const kExtrinsic =
    "    T_body_camera: [0, 0, 1, 0.5, -1, 0, 0, 0.1, 0, -1, 0, 1.0, 0, 0, 0, 1]\n";

TEST(FswConfig, AReplayedRecordingsMeiCameraReplacesTheConfiguredLensAndMounting) {
  FswConfig c;
  std::string error;
  ASSERT_TRUE(parse_fsw_config(rover_yaml(), (test::source_dir() / "config" / "rover.yaml").string(), c, error)) << error;
  ASSERT_EQ(c.camera.lens.kind, vision::LensKind::kPinholeRadTan);
  const std::string file = write_recording_yaml(
      "omni", std::string("cameras:\n  camera0:\n    directory: camera0\n    image_size: [640, 480]\n    rate_hz: 15\n"
                          "    lens:\n      model: omni\n      intrinsics: [330, 331, 319.5, 239.5]\n      xi: 1.2\n"
                          "      distortion_model: none\n      distortion: []\n") + kExtrinsic);
  bool applied = false;
  ASSERT_TRUE(apply_recording_calibration(file, c, applied, error)) << error;
  EXPECT_TRUE(applied);
  EXPECT_EQ(c.camera.lens.kind, vision::LensKind::kUnifiedOmni);
  EXPECT_DOUBLE_EQ(c.camera.lens.xi, 1.2);
  EXPECT_DOUBLE_EQ(c.camera.lens.fy, 331.0);
  EXPECT_EQ(c.camera.lens.width, 640);
  EXPECT_NEAR(c.camera.eta_body_camera.t.x(), 0.5, 1e-12);
  EXPECT_NEAR(c.camera.eta_body_camera.t.z(), 1.0, 1e-12);
}

TEST(FswConfig, ARecordingWithoutACameraKeepsTheConfiguredOneAndAWrongSizeIsRefusedAtItsLine) {
  FswConfig c;
  std::string error;
  ASSERT_TRUE(parse_fsw_config(rover_yaml(), (test::source_dir() / "config" / "rover.yaml").string(), c, error)) << error;
  const double fx = c.camera.lens.fx;
  bool applied = true;
  ASSERT_TRUE(apply_recording_calibration(write_recording_yaml("none", "source: {dataset: test}\n"), c, applied, error));
  EXPECT_FALSE(applied);
  EXPECT_EQ(c.camera.lens.fx, fx);
  const std::string wrong = write_recording_yaml(
      "size", std::string("cameras:\n  camera0:\n    image_size: [752, 480]\n    lens:\n      model: pinhole\n"
                          "      intrinsics: [400, 400, 319.5, 239.5]\n") + kExtrinsic);
  EXPECT_FALSE(apply_recording_calibration(wrong, c, applied, error));
  EXPECT_NE(error.find("recording.yaml:5: cameras.camera0.image_size: expected the configuration's camera size 640 x 480"),
            std::string::npos) << error;
  const std::string no_xi = write_recording_yaml(
      "noxi", std::string("cameras:\n  camera0:\n    image_size: [640, 480]\n    lens:\n      model: omni\n"
                          "      intrinsics: [330, 330, 319.5, 239.5]\n") + kExtrinsic);
  EXPECT_FALSE(apply_recording_calibration(no_xi, c, applied, error));
  EXPECT_NE(error.find("xi"), std::string::npos) << error;
}

}  // namespace
}  // namespace cairn::app
