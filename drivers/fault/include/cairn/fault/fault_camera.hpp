#pragma once
// A hal::Camera that breaks the frames of another one: dropped frames, frozen frames (the previous image again
// under a new time), black or saturated frames, and timestamp gaps or jumps. Each frame is copied into the
// decorator's own pool (drivers/common FramePool) so it can be altered; the inner frame is released at once.
#include <cstdint>
#include <memory>

#include "cairn/drivers/frame_pool.hpp"
#include "cairn/fault/fault_plan.hpp"
#include "cairn/hal/camera.hpp"

namespace cairn::fault {

struct CameraFaultPlan {
  std::uint64_t seed = 1;
  double drop = 0.0;  // probability per frame
  std::array<Window, kMaxWindows> dropped{};    // every frame inside is lost (a camera that stopped)
  std::array<Window, kMaxWindows> frozen{};     // the last good image is handed out again with new times
  std::array<Window, kMaxWindows> black{};
  std::array<Window, kMaxWindows> saturated{};
  std::array<TimeJump, kMaxWindows> time_jumps{};
};

struct CameraFaultCounters {
  std::uint64_t dropped = 0;
  std::uint64_t frozen = 0;
  std::uint64_t black = 0;
  std::uint64_t saturated = 0;
  std::uint64_t time_shifted = 0;
  std::uint64_t pool_exhausted = 0;
};

class FaultCamera final : public hal::Camera {
 public:
  FaultCamera(hal::Camera& inner, const CameraFaultPlan& plan) noexcept
      : inner_(inner), plan_(plan), random_(plan.seed) {}
  // Allocates: `slots` images of at most width x height (frames larger than that are passed on as drops).
  [[nodiscard]] Status init(std::uint32_t slots, std::int32_t width, std::int32_t height);
  void set_origin(Timestamp origin) noexcept { timeline_.set_origin(origin); }

  [[nodiscard]] Status start() noexcept override { return inner_.start(); }
  [[nodiscard]] Status stop() noexcept override { return inner_.stop(); }
  [[nodiscard]] Status acquire_latest(hal::CameraFrame& out) noexcept override;
  [[nodiscard]] Status release(std::uint32_t handle) noexcept override { return pool_.release(handle); }
  [[nodiscard]] hal::CameraCounters counters() const noexcept override;
  [[nodiscard]] const CameraFaultCounters& fault_counters() const noexcept { return counters_; }

 private:
  hal::Camera& inner_;
  CameraFaultPlan plan_;
  FaultRandom random_;
  FaultTimeline timeline_;
  drivers::FramePool pool_;
  std::unique_ptr<std::uint8_t[]> last_;  // the last good image, for frozen frames
  std::int32_t last_width_ = 0;
  std::int32_t last_height_ = 0;
  CameraFaultCounters counters_{};
};

}  // namespace cairn::fault
