#pragma once
// JPEG decoding for the converters (libjpeg-turbo; tools only, never the flight software).
#include <string>

#include "cairn/convert/png_reader.hpp"

namespace cairn::convert {

// Reads `path` as 8-bit grey: the decoder's JCS_GRAYSCALE output, which for a YCbCr JPEG is its luma (Y)
// channel as coded, with no colour conversion. Any libjpeg warning (a truncated file, corrupt entropy data)
// is an error: a frame the decoder had to patch is not the frame that was recorded. Throws std::runtime_error
// with the file name and libjpeg's message.
[[nodiscard]] GrayImage read_jpeg_gray(const std::string& path);

}  // namespace cairn::convert
