#include "cairn/fault/fault_camera.hpp"

#include <cstring>
#include <new>

namespace cairn::fault {

Status FaultCamera::init(std::uint32_t slots, std::int32_t width, std::int32_t height) {
  if (const Status s = pool_.init(slots, width, height); !ok(s)) return s;
  last_.reset(new (std::nothrow) std::uint8_t[static_cast<std::size_t>(width) * static_cast<std::size_t>(height)]);
  return last_ ? Status::kOk : Status::kFull;
}

Status FaultCamera::acquire_latest(hal::CameraFrame& out) noexcept {
  if (!pool_.initialised()) return Status::kConfig;
  hal::CameraFrame in;
  const Status s = inner_.acquire_latest(in);
  if (!ok(s)) return s;
  const double t = timeline_.seconds(in.time);
  const hal::ImageView& im = in.image;
  const bool fits = im.width <= pool_.width() && im.height <= pool_.height() && !im.empty();
  if (!fits || inside_any(plan_.dropped, t) || random_.chance(plan_.drop)) {
    (void)inner_.release(in.handle);
    ++counters_.dropped;
    return Status::kEmpty;
  }
  std::uint32_t slot = 0;
  if (!ok(pool_.claim(slot))) {
    (void)inner_.release(in.handle);
    ++counters_.pool_exhausted;
    return Status::kFull;
  }
  std::uint8_t* const pixels = pool_.data(slot);
  const auto row = static_cast<std::size_t>(im.width);
  const std::size_t bytes = row * static_cast<std::size_t>(im.height);
  const bool frozen = inside_any(plan_.frozen, t) && last_width_ == im.width && last_height_ == im.height;
  if (frozen) {
    std::memcpy(pixels, last_.get(), bytes);
    ++counters_.frozen;
  } else {
    for (std::int32_t y = 0; y < im.height; ++y) {
      std::memcpy(pixels + static_cast<std::size_t>(y) * row, im.data + static_cast<std::ptrdiff_t>(y) * im.stride, row);
    }
    std::memcpy(last_.get(), pixels, bytes);
    last_width_ = im.width;
    last_height_ = im.height;
  }
  (void)inner_.release(in.handle);
  if (inside_any(plan_.black, t)) {
    std::memset(pixels, 0, bytes);
    ++counters_.black;
  } else if (inside_any(plan_.saturated, t)) {
    std::memset(pixels, 255, bytes);
    ++counters_.saturated;
  }
  out = in;
  out.handle = slot;
  out.image = hal::ImageView{pixels, im.width, im.height, im.width};
  const Duration shift = jump_at(plan_.time_jumps, t);
  if (shift.ns != 0) {
    out.time += shift;
    ++counters_.time_shifted;
  }
  return Status::kOk;
}

hal::CameraCounters FaultCamera::counters() const noexcept {
  hal::CameraCounters c = inner_.counters();
  // A frame this decorator dropped is lost as a driver's own drop would be: the flight software sees it there.
  c.drops += counters_.dropped;
  c.pool_exhausted += counters_.pool_exhausted;
  return c;
}

}  // namespace cairn::fault
