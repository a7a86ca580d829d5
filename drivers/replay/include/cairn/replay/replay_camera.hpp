#pragma once
// hal::Camera replaying a recording's camera folder: `frames.csv` (header line, then `timestamp_ns,filename`)
// and the PGM files it names. The index and the frame pool are allocated in open(); acquire_latest() reads
// the newest frame due on the clock straight into a free pool slot, without touching the heap.
#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "cairn/core/status.hpp"
#include "cairn/core/time.hpp"
#include "cairn/drivers/frame_pool.hpp"
#include "cairn/hal/camera.hpp"
#include "cairn/hal/clock.hpp"

namespace cairn::replay {

struct ReplayCameraConfig {
  std::string directory;          // the camera folder, e.g. <recording>/camera0
  std::uint32_t pool_size = 4;    // frames the application may hold at once (1..32)
  std::int32_t max_width = 2048;  // frames larger than this are counted as incomplete and skipped
  std::int32_t max_height = 2048;
  Duration time_offset{};         // added to every recorded time (0: the recording's own timeline)
};

class ReplayCamera final : public hal::Camera {
 public:
  static constexpr std::uint32_t kMaxPool = drivers::FramePool::kMaxSlots;

  explicit ReplayCamera(hal::Clock& clock) noexcept : clock_(clock) {}

  // Init: reads and checks frames.csv (kNotFound, kIoError; kInvalidInput with bad_line() set for a
  // malformed or out-of-order line), allocates the pool (kConfig for a pool size or image size out of range).
  [[nodiscard]] Status open(const ReplayCameraConfig& config);
  [[nodiscard]] std::uint64_t bad_line() const noexcept { return bad_line_; }
  [[nodiscard]] std::size_t frame_count() const noexcept { return index_.size(); }
  [[nodiscard]] Timestamp frame_time(std::size_t i) const noexcept { return Timestamp::from_ns(index_[i].time_ns) + offset_; }
  // True once the last frame of the index has been handed out or skipped.
  [[nodiscard]] bool finished() const noexcept { return next_ >= index_.size(); }

  [[nodiscard]] Status start() noexcept override;
  [[nodiscard]] Status stop() noexcept override;
  // kEmpty: not started, or no new frame is due. kFull: every slot is held (counted in pool_exhausted; the
  // frame stays due). kInvalidInput: the due frame's file was missing or malformed (counted as incomplete and
  // skipped). Frames due but older than the one handed out are counted as drops; sequence = the frame's
  // index in frames.csv, so the application sees the same gaps.
  [[nodiscard]] Status acquire_latest(hal::CameraFrame& out) noexcept override;
  [[nodiscard]] Status release(std::uint32_t handle) noexcept override;
  [[nodiscard]] hal::CameraCounters counters() const noexcept override { return counters_; }

 private:
  struct Entry {
    std::int64_t time_ns = 0;
    std::uint32_t name_offset = 0;
    std::uint32_t name_length = 0;
  };

  hal::Clock& clock_;
  std::string directory_;
  std::vector<Entry> index_;
  std::vector<char> names_;
  std::vector<char> path_;               // directory + '/' + the longest name + NUL, sized at open
  drivers::FramePool pool_;                  // pool_size slots of max_width x max_height (the camera drivers' pool)
  std::unique_ptr<std::uint8_t[]> scratch_;  // one 16-bit frame
  std::size_t slot_bytes_ = 0;
  std::int32_t max_width_ = 0;
  std::int32_t max_height_ = 0;
  Duration offset_{};
  std::size_t next_ = 0;  // first index entry not yet handed out or skipped
  bool started_ = false;
  std::uint64_t bad_line_ = 0;
  hal::CameraCounters counters_{};
};

}  // namespace cairn::replay
