#pragma once
// Scripted hal devices for tests: a CAN bus that delivers a prepared list of frames, and a camera that delivers
// prepared frame times with a known pixel pattern (optionally with padded rows). Storage is prepared before the
// code under test runs, so the runtime calls do not allocate.
#include <cstdint>
#include <span>
#include <vector>

#include "cairn/hal/camera.hpp"
#include "cairn/hal/can_bus.hpp"

namespace cairn::test {

class ScriptedCanBus final : public hal::CanBus {
 public:
  std::vector<hal::CanFrame> pending;  // delivered in order, as many per receive() as fit
  Status receive_status = Status::kOk;  // returned when nothing is left

  Status receive(std::span<hal::CanFrame> out, std::size_t& count) noexcept override {
    count = 0;
    while (count < out.size() && next_ < pending.size()) out[count++] = pending[next_++];
    return count > 0 ? Status::kOk : receive_status;
  }
  Status send(const hal::CanFrame&) noexcept override { return Status::kUnsupported; }
  Status set_filters(std::span<const hal::CanFilter>) noexcept override { return Status::kOk; }
  hal::CanBusState state() const noexcept override { return hal::CanBusState::kErrorActive; }
  hal::CanBusCounters counters() const noexcept override { return {}; }
  [[nodiscard]] bool finished() const noexcept { return next_ >= pending.size(); }

 private:
  std::size_t next_ = 0;
};

// Frames of width x height pixels, rows `stride` bytes apart; pixel (x, y) of frame k is value(x, y, k) and the
// row padding holds 0xEE. One pool slot: a frame must be released before the next is handed out.
class ScriptedCamera final : public hal::Camera {
 public:
  ScriptedCamera(std::int32_t width, std::int32_t height, std::int32_t stride)
      : w_(width), h_(height), s_(stride), pixels_(static_cast<std::size_t>(stride) * static_cast<std::size_t>(height)) {}
  std::vector<std::int64_t> times;  // ns, one frame each

  Status start() noexcept override { return Status::kOk; }
  Status stop() noexcept override { return Status::kOk; }
  Status acquire_latest(hal::CameraFrame& out) noexcept override {
    if (held_ || next_ >= times.size()) return Status::kEmpty;
    for (std::int32_t y = 0; y < h_; ++y) {
      for (std::int32_t x = 0; x < s_; ++x) {
        pixels_[static_cast<std::size_t>(y * s_ + x)] = x < w_ ? value(x, y, next_) : 0xEE;
      }
    }
    out.handle = 0;
    out.time = Timestamp::from_ns(times[next_]);
    out.sequence = next_++;
    out.image = hal::ImageView{pixels_.data(), w_, h_, s_};
    held_ = true;
    return Status::kOk;
  }
  Status release(std::uint32_t handle) noexcept override {
    if (handle != 0 || !held_) return Status::kInvalidInput;
    held_ = false;
    return Status::kOk;
  }
  hal::CameraCounters counters() const noexcept override { return {}; }
  [[nodiscard]] bool held() const noexcept { return held_; }
  [[nodiscard]] static std::uint8_t value(std::int32_t x, std::int32_t y, std::size_t k) noexcept {
    return static_cast<std::uint8_t>(x + 3 * y + 7 * static_cast<std::int32_t>(k));
  }

 private:
  std::int32_t w_, h_, s_;
  std::vector<std::uint8_t> pixels_;
  std::size_t next_ = 0;
  bool held_ = false;
};

}  // namespace cairn::test
