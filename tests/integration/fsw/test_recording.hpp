#pragma once
// A tiny rover recording written by the tests (docs/recording-format.md): can.log with WHEEL_ENCODERS (100 Hz)
// and GYRO_RATES (200 Hz) frames encoded with config/rover.dbc and sealed with their counter and CRC, and
// camera0/ with textured PGM frames at 15 Hz. The rover drives straight at `speed` while turning at `yaw_rate`.
#include <filesystem>
#include <string>

namespace cairn::test {

struct TestRecordingOptions {
  double duration_s = 2.0;
  double speed_mps = 0.5;
  double yaw_rate_radps = 0.1;
  int width = 640;
  int height = 480;
  double camera_rate_hz = 15.0;
  bool camera = true;
  bool can = true;
  long long start_ns = 1'000'000'000;  // the recording's timeline starts here
};

// Writes the recording into `dir` (created). Returns an empty string, or what went wrong.
[[nodiscard]] std::string write_test_recording(const std::filesystem::path& dir, const TestRecordingOptions& o);

}  // namespace cairn::test
