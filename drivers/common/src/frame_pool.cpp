#include "cairn/drivers/frame_pool.hpp"

#include <bit>
#include <cstring>
#include <new>

namespace cairn::drivers {

Status FramePool::init(std::uint32_t slots, std::int32_t width, std::int32_t height) {
  if (slots == 0 || slots > kMaxSlots || width <= 0 || height <= 0) return Status::kConfig;
  if (storage_ != nullptr && slots == slots_ && width == width_ && height == height_) {
    in_use_ = 0;
    return Status::kOk;
  }
  const std::size_t bytes = static_cast<std::size_t>(slots) * static_cast<std::size_t>(width) *
                            static_cast<std::size_t>(height);
  storage_.reset(new (std::nothrow) std::uint8_t[bytes]);
  if (storage_ == nullptr) return Status::kFull;
  std::memset(storage_.get(), 0, bytes);  // touch every page now, not on the first frame
  slots_ = slots;
  width_ = width;
  height_ = height;
  in_use_ = 0;
  return Status::kOk;
}

Status FramePool::claim(std::uint32_t& slot) noexcept {
  const std::uint32_t all = slots_ >= 32 ? 0xFFFF'FFFFU : ((1U << slots_) - 1U);
  const std::uint32_t free_mask = ~in_use_ & all;
  if (free_mask == 0) return Status::kFull;
  slot = static_cast<std::uint32_t>(std::countr_zero(free_mask));
  in_use_ |= 1U << slot;
  return Status::kOk;
}

void FramePool::abandon(std::uint32_t slot) noexcept {
  if (slot < slots_) in_use_ &= ~(1U << slot);
}

Status FramePool::release(std::uint32_t slot) noexcept {
  if (slot >= slots_ || (in_use_ & (1U << slot)) == 0) return Status::kInvalidInput;
  in_use_ &= ~(1U << slot);
  return Status::kOk;
}

std::uint8_t* FramePool::data(std::uint32_t slot) noexcept {
  if (slot >= slots_) return nullptr;
  return storage_.get() + static_cast<std::size_t>(slot) * static_cast<std::size_t>(width_) *
                              static_cast<std::size_t>(height_);
}

hal::ImageView FramePool::view(std::uint32_t slot) const noexcept {
  if (slot >= slots_) return {};
  const std::uint8_t* p = storage_.get() + static_cast<std::size_t>(slot) * static_cast<std::size_t>(width_) *
                                               static_cast<std::size_t>(height_);
  return hal::ImageView{p, width_, height_, width_};
}

std::uint32_t FramePool::held() const noexcept { return static_cast<std::uint32_t>(std::popcount(in_use_)); }

}  // namespace cairn::drivers
