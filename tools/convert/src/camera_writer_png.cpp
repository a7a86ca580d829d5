// CameraWriter::add_png lives apart from the rest of the writer so that the writer library needs no libpng
// (cairn-sim links it without).
#include <stdexcept>

#include "cairn/convert/png_reader.hpp"
#include "cairn/convert/recording_writer.hpp"
#include "cairn/replay/pgm.hpp"

namespace cairn::convert {

void CameraWriter::add_png(std::int64_t time_ns, const std::string& png_path) {
  const GrayImage image = read_png_gray(png_path);
  check_next(time_ns, image.width, image.height, png_path);
  const std::string out = (dir_ / next_name()).string();
  const Status s = image.sixteen_bit() ? replay::write_pgm16(out.c_str(), image.width, image.height, image.data16)
                                       : replay::write_pgm8(out.c_str(), image.width, image.height, image.data8);
  if (!ok(s)) throw std::runtime_error(out + ": cannot write PGM");
  added(time_ns);
}

}  // namespace cairn::convert
