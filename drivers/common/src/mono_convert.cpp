#include "cairn/drivers/mono_convert.hpp"

#include <algorithm>
#include <cstring>

namespace cairn::drivers {

Status convert_to_mono8(const SourceImage& src, std::uint8_t* dst, std::int32_t dst_stride,
                        std::uint32_t y16_shift) noexcept {
  const std::int32_t bpp = bytes_per_pixel(src.format);
  if (bpp == 0) return Status::kUnsupported;
  if (src.data == nullptr || dst == nullptr || src.width <= 0 || src.height <= 0 || dst_stride < src.width ||
      static_cast<std::int64_t>(src.stride) < static_cast<std::int64_t>(src.width) * bpp || y16_shift > 15) {
    return Status::kInvalidInput;
  }
  if (src.size < min_image_bytes(src.width, src.height, src.stride, src.format)) return Status::kInvalidInput;

  const auto w = static_cast<std::size_t>(src.width);
  for (std::int32_t y = 0; y < src.height; ++y) {
    const std::uint8_t* in = src.data + static_cast<std::ptrdiff_t>(y) * src.stride;
    std::uint8_t* out = dst + static_cast<std::ptrdiff_t>(y) * dst_stride;
    switch (src.format) {
      case hal::PixelFormat::kMono8:
        std::memcpy(out, in, w);
        break;
      case hal::PixelFormat::kMono16:
        for (std::size_t x = 0; x < w; ++x) {
          const auto v = static_cast<std::uint32_t>(in[2 * x]) | (static_cast<std::uint32_t>(in[2 * x + 1]) << 8);
          out[x] = static_cast<std::uint8_t>(std::min<std::uint32_t>(v >> y16_shift, 255U));
        }
        break;
      case hal::PixelFormat::kYuyv:
        for (std::size_t x = 0; x < w; ++x) out[x] = in[2 * x];
        break;
      case hal::PixelFormat::kRgb8:
        return Status::kUnsupported;
    }
  }
  return Status::kOk;
}

}  // namespace cairn::drivers
