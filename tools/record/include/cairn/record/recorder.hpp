#pragma once
// cairn-record's core: polls a hal::CanBus and a hal::Camera and writes what they deliver into a recording
// directory (docs/recording-format.md) as it arrives: can.log lines in candump -L form, camera0/NNNNNN.pgm frames
// and their frames.csv rows. Every row is flushed when its data is on disk, so a recording cut short (power,
// SIGKILL) keeps every frame it indexed. recording.yaml is written at open() (so that a cut recording is still
// readable) and again at close() with the final counts. Ground tool: allocates and uses stdio freely.
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include "cairn/convert/recording_writer.hpp"
#include "cairn/core/status.hpp"
#include "cairn/hal/camera.hpp"
#include "cairn/hal/can_bus.hpp"

namespace cairn::record {

struct RecorderOptions {
  std::filesystem::path out;           // the recording directory; must not exist or be empty
  std::string can_interface = "can0";  // the name written into can.log lines
  std::size_t can_batch = 64;          // frames read per poll
  convert::RecordingDescription description;  // calibration and provenance for recording.yaml
};

struct RecorderCounters {
  std::uint64_t can_frames = 0;
  std::uint64_t camera_frames = 0;
  std::uint64_t camera_errors = 0;     // acquire_latest() failures other than kEmpty
  std::uint64_t can_errors = 0;        // receive() failures other than kEmpty
  std::uint64_t write_errors = 0;      // frames that could not be written (disk full, ...)
  std::uint64_t out_of_order_frames = 0;  // camera frames not after the previous one: not indexed
};

class Recorder {
 public:
  // Either source may be null (CAN only, camera only). Creates the directory and the files.
  [[nodiscard]] Status open(const RecorderOptions& options, hal::CanBus* can, hal::Camera* camera);
  // Reads what is waiting (at most one CAN batch and one frame) and writes it. kOk also when nothing was there.
  [[nodiscard]] Status poll();
  // Flushes and closes the files and rewrites recording.yaml with the counts.
  [[nodiscard]] Status close();
  ~Recorder();

  [[nodiscard]] const RecorderCounters& counters() const noexcept { return counters_; }
  [[nodiscard]] const std::string& last_error() const noexcept { return last_error_; }

 private:
  void write_description();
  [[nodiscard]] Status poll_can();
  [[nodiscard]] Status poll_camera();

  RecorderOptions options_;
  hal::CanBus* can_ = nullptr;
  hal::Camera* camera_ = nullptr;
  std::FILE* can_log_ = nullptr;
  std::FILE* frames_csv_ = nullptr;
  std::vector<hal::CanFrame> batch_;
  std::int64_t last_frame_ns_ = -1;
  std::int32_t width_ = 0;
  std::int32_t height_ = 0;
  RecorderCounters counters_{};
  std::string last_error_;
};

}  // namespace cairn::record
