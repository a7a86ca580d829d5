#pragma once
// cairn-fsw --faults FILE: the fault-injection plan of a test run (APP-19..20), read at start like the rover
// configuration (file:line errors, unknown keys are errors). The plan drives drivers/fault's decorators, which
// cairn-fsw puts between its drivers and the flight software. Init only: allocates, uses yaml-cpp.
//
// Windows are flat lists of numbers, seconds from the start of the run's timeline:
//   silence: [start, duration, start, duration, ...]         (at most 4 windows)
//   time_jumps: [start, duration, offset, ...]               (offset in s; negative jumps backward)
// Example (docs/configuration.md, "Fault injection"):
//   format: cairn-faults
//   version: 1
//   seed: 7
//   can: {silence: [20, 3], corrupt_checksum: 0.01, duplicate: 0.01}
//   camera: {black: [40, 1], frozen: [50, 2]}
//   link: {down: [60, 5]}
//   decoded: {gyro_nan: 0.05, wheel_huge: 0.02, windows: [30, 10]}
#include <string>

#include "cairn/app/decoded_faults.hpp"
#include "cairn/fault/fault_camera.hpp"
#include "cairn/fault/fault_can_bus.hpp"
#include "cairn/fault/fault_plan.hpp"

namespace cairn::app {

struct FaultConfig {
  bool can_enabled = false;
  fault::CanFaultPlan can{};
  bool camera_enabled = false;
  fault::CameraFaultPlan camera{};
  bool clock_enabled = false;
  std::array<fault::TimeJump, fault::kMaxWindows> clock_jumps{};
  bool link_enabled = false;
  std::array<fault::Window, fault::kMaxWindows> link_down{};
  bool decoded_enabled = false;
  DecodedFaultPlan decoded{};  // NaN/inf/huge decoded odometry values (decoded_faults.hpp)
};

// Reads `path` into `out`; false with `error` = "file:line: key: what is wrong (expected ...)".
[[nodiscard]] bool load_fault_config(const std::string& path, FaultConfig& out, std::string& error);
// The same from text (tests).
[[nodiscard]] bool parse_fault_config(std::string_view text, const std::string& filename, FaultConfig& out,
                                      std::string& error);

}  // namespace cairn::app
