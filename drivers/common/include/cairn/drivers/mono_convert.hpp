#pragma once
// Conversion of the device pixel formats the camera drivers accept into the 8-bit mono view of hal::Camera.
// One function for every format so that V4L2 and Aravis share the same (tested) arithmetic.
#include <cstddef>
#include <cstdint>

#include "cairn/core/status.hpp"
#include "cairn/hal/camera.hpp"

namespace cairn::drivers {

struct SourceImage {
  const std::uint8_t* data = nullptr;
  std::size_t size = 0;          // bytes valid at data
  std::int32_t width = 0;
  std::int32_t height = 0;
  std::int32_t stride = 0;       // bytes per row in the source
  hal::PixelFormat format = hal::PixelFormat::kMono8;
};

// Bytes per pixel of a source format (kRgb8 is not accepted by the converters and returns 0).
[[nodiscard]] constexpr std::int32_t bytes_per_pixel(hal::PixelFormat f) noexcept {
  switch (f) {
    case hal::PixelFormat::kMono8: return 1;
    case hal::PixelFormat::kMono16: return 2;
    case hal::PixelFormat::kYuyv: return 2;
    case hal::PixelFormat::kRgb8: return 0;
  }
  return 0;
}

// The smallest byte count that holds every pixel of the image: the last row need not be padded to the stride.
[[nodiscard]] constexpr std::size_t min_image_bytes(std::int32_t width, std::int32_t height, std::int32_t stride,
                                                    hal::PixelFormat f) noexcept {
  if (width <= 0 || height <= 0) return 0;
  return static_cast<std::size_t>(stride) * static_cast<std::size_t>(height - 1) +
         static_cast<std::size_t>(width) * static_cast<std::size_t>(bytes_per_pixel(f));
}

// Writes `src` as mono8 into `dst` (dst_stride bytes per row, at least src.width wide).
//  - Mono8: copied.
//  - Mono16 (little-endian, V4L2 Y16 and GenICam Mono16): value >> y16_shift, saturated at 255, so a sensor
//    whose data sits in the low bits (10/12-bit in a 16-bit word) can be mapped with shift 2/4.
//  - YUYV (Y0 U Y1 V): the luma samples.
// kInvalidInput when the source is shorter than min_image_bytes (a short buffer), kUnsupported for other formats.
[[nodiscard]] Status convert_to_mono8(const SourceImage& src, std::uint8_t* dst, std::int32_t dst_stride,
                                      std::uint32_t y16_shift) noexcept;

}  // namespace cairn::drivers
