#pragma once
// FramePool: the fixed set of mono8 image slots a camera driver hands to the application. Allocated once at
// start (the only heap use of a camera driver), then slots cycle free -> held -> free without touching the heap.
// Shared by the V4L2 and Aravis drivers (and usable by any other camera driver).
#include <cstddef>
#include <cstdint>
#include <memory>

#include "cairn/core/status.hpp"
#include "cairn/hal/camera.hpp"

namespace cairn::drivers {

class FramePool {
 public:
  static constexpr std::uint32_t kMaxSlots = 32;

  // Allocates `slots` images of width x height (stride = width). Calling it again with the same geometry keeps
  // the storage (a reopen must not allocate); a different geometry reallocates (init/start only).
  [[nodiscard]] Status init(std::uint32_t slots, std::int32_t width, std::int32_t height);

  // Takes a free slot for the driver to write into; kFull when the application holds every slot.
  [[nodiscard]] Status claim(std::uint32_t& slot) noexcept;
  // Gives a claimed slot back without handing it out (the conversion failed).
  void abandon(std::uint32_t slot) noexcept;
  // The application returns a slot it was handed; kInvalidInput for a slot it does not hold.
  [[nodiscard]] Status release(std::uint32_t slot) noexcept;

  [[nodiscard]] std::uint8_t* data(std::uint32_t slot) noexcept;
  [[nodiscard]] hal::ImageView view(std::uint32_t slot) const noexcept;

  [[nodiscard]] std::uint32_t slots() const noexcept { return slots_; }
  [[nodiscard]] std::int32_t width() const noexcept { return width_; }
  [[nodiscard]] std::int32_t height() const noexcept { return height_; }
  [[nodiscard]] std::uint32_t held() const noexcept;
  [[nodiscard]] bool initialised() const noexcept { return storage_ != nullptr; }

 private:
  std::unique_ptr<std::uint8_t[]> storage_;
  std::uint32_t slots_ = 0;
  std::int32_t width_ = 0;
  std::int32_t height_ = 0;
  std::uint32_t in_use_ = 0;  // bit i set: slot i claimed by the driver or held by the application
};

}  // namespace cairn::drivers
