#pragma once
// The typed configuration of cairn-fsw (config/rover.yaml, every key in docs/configuration.md), read once at
// start through ConfigFile/ConfigNode: each value is range-checked, unknown keys are errors, and the first
// problem is reported as "file:line: key: what is wrong (expected ...)". Init-time only (allocates).
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "cairn/core/point_quaternion.hpp"
#include "cairn/core/time.hpp"
#include "cairn/slam/rover_slam.hpp"
#include "cairn/exec/realtime.hpp"
#include "cairn/exec/schedule.hpp"
#include "cairn/hal/camera.hpp"
#include "cairn/integrity/input_gate.hpp"
#include "cairn/integrity/integrity_monitor.hpp"
#include "cairn/odometry/odometry_tracker.hpp"
#include "cairn/vision/feature_extractor.hpp"
#include "cairn/vision/lens_model.hpp"

namespace cairn::app {

enum class CameraDriver : std::uint8_t { kV4l2, kAravis, kReplay };

// The executive's tasks, in the order of the schedule table in the configuration.
enum class TaskId : std::uint8_t { kCanRx, kCameraRx, kEstimate, kTelemetry, kHealth };
inline constexpr std::size_t kTaskCount = 5;
inline constexpr std::array<const char*, kTaskCount> kTaskNames{"can_rx", "camera_rx", "estimate", "telemetry",
                                                                 "health"};

struct CanSettings {
  std::string interface = "can0";
  std::string dbc_path;                 // absolute, or relative to the working directory after loading
  // The DBC messages the flight program keeps (the rest of the file is read and dropped, so a vehicle DBC of any
  // size fits the flight maxima); empty keeps every message.
  std::vector<std::string> messages;
  std::uint32_t max_frames_per_cycle = 32;
  bool accelerometer = false;
};

struct CameraSettings {
  CameraDriver driver = CameraDriver::kV4l2;
  std::string device = "/dev/video0";
  std::int32_t width = 640;
  std::int32_t height = 480;
  double rate_hz = 15.0;
  hal::PixelFormat pixel_format = hal::PixelFormat::kMono8;
  std::uint32_t pool_slots = 4;
  vision::LensParams lens{};
  PointQuaternion eta_body_camera{};
};

// MAVLink 2 output to an autopilot (section telemetry.mavlink, or cairn-fsw --mavlink; docs/mavlink.md).
struct MavlinkSettings {
  bool enabled = false;
  std::string destination;
  std::uint8_t system_id = 1;       // the autopilot's, as a companion computer's component would be
  std::uint8_t component_id = 197;  // MAV_COMP_ID_VISUAL_INERTIAL_ODOMETRY
};

struct TelemetrySettings {
  std::string destination = "127.0.0.1:5600";
  double pose_rate_hz = 10.0;
  MavlinkSettings mavlink{};
};

// One rate group (section executive.groups; fsw/exec RateGroups): a name, the CPU its thread is pinned to, and its
// tasks. cairn-fsw's tasks share the estimator's state except the vision front end's, so camera_rx is the one task
// that may have a group of its own; every other task is in the group of `estimate` (the main group, run on the
// main thread). No `groups`: one group holds every task, the single executive. The groups keep the order in which
// they are listed: when they share one thread (fast replay, the fallback), each frame runs them in that order.
struct GroupSettings {
  std::string name;
  int core = -1;                               // -1: the fallback core (realtime.cpu)
  std::array<bool, kTaskCount> tasks{};        // indexed by TaskId
};

struct HeartbeatSettings {
  bool enabled = false;
  std::string chip = "gpiochip0";
  std::uint32_t line = 0;
};

struct FswConfig {
  std::string file;  // where it was read from
  odometry::OdometryTrackerConfig odometry{};
  CanSettings can{};
  CameraSettings camera{};
  vision::ExtractorConfig features{};
  slam::RoverSlamConfig estimator{};
  exec::ExecutiveConfig executive{};
  std::array<exec::TaskSpec, kTaskCount> tasks{};  // indexed by TaskId; names point at kTaskNames
  std::vector<GroupSettings> groups;               // at least one, in the order listed
  std::size_t main_group = 0;                      // the index of the group that holds estimate
  TelemetrySettings telemetry{};
  HeartbeatSettings heartbeat{};
  exec::RealtimeConfig realtime{};
  integrity::IntegrityConfig integrity{};  // section `integrity` (optional): divergence checks and reset policy
  integrity::InputGateConfig input_gate{}; // the same section: limits of decoded odometry values
};

// Reads and checks `filename`. On failure returns false with `error` = "file:line: key: what (expected ...)".
[[nodiscard]] bool load_fsw_config(const std::string& filename, FswConfig& out, std::string& error);
// The same from text (tests); paths are relative to the folder of `filename`.
[[nodiscard]] bool parse_fsw_config(std::string_view text, const std::string& filename, FswConfig& out,
                                    std::string& error);

// A recording's camera calibration (recording.yaml `cameras.camera0`: lens and T_body_camera, the keys of
// docs/recording-format.md, read as the configuration's camera.lens) in place of the configuration's, so that
// one configuration replays recordings of different cameras. `applied` is false, and nothing changes, when the
// file has no cameras.camera0. False with `error` = "file:line: key: what" on a malformed block or an image
// size other than the configuration's camera.width x height (the buffers are sized by those).
[[nodiscard]] bool apply_recording_calibration(const std::string& recording_yaml, FswConfig& config, bool& applied,
                                               std::string& error);

// The 4x4 row-major homogeneous transform as a point-quaternion; false when the rotation block is not a proper
// rotation (orthonormal within 1e-6, determinant +1) or the last row is not (0, 0, 0, 1).
[[nodiscard]] bool pose_from_matrix(const std::array<double, 16>& t_row_major, PointQuaternion& out) noexcept;

}  // namespace cairn::app
