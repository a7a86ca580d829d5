// libjpeg reports errors through a callback that must not return; the callback longjmps back to decode(),
// whose frame holds nothing with a destructor between setjmp and the jump (the pixels' vector is the caller's
// and is only resized there).
#include "cairn/convert/jpeg_reader.hpp"

#include <csetjmp>
#include <cstdio>
#include <stdexcept>

// jpeglib.h needs FILE and size_t declared before it.
#include <jpeglib.h>

#include "cairn/convert/recording_writer.hpp"

namespace cairn::convert {
namespace {

struct ErrorManager {
  jpeg_error_mgr base;  // first member: libjpeg hands back a pointer to it
  std::jmp_buf jump;
  char message[JMSG_LENGTH_MAX];
};

[[noreturn]] void on_error(j_common_ptr cinfo) {
  auto* e = reinterpret_cast<ErrorManager*>(cinfo->err);
  (*cinfo->err->format_message)(cinfo, e->message);
  std::longjmp(e->jump, 1);
}

// Level -1 is a warning (premature end of data, corrupt entropy data): fatal here. Trace levels are ignored.
void on_message(j_common_ptr cinfo, int level) {
  if (level < 0) on_error(cinfo);
}

// Returns true with `out` filled, or false with the decoder's message in `e.message`.
bool decode(const unsigned char* data, unsigned long size, ErrorManager& e, GrayImage& out) {
  jpeg_decompress_struct cinfo{};
  cinfo.err = jpeg_std_error(&e.base);
  e.base.error_exit = on_error;
  e.base.emit_message = on_message;
  e.message[0] = '\0';
  if (setjmp(e.jump) != 0) {
    jpeg_destroy_decompress(&cinfo);
    return false;
  }
  jpeg_create_decompress(&cinfo);
  jpeg_mem_src(&cinfo, data, size);
  (void)jpeg_read_header(&cinfo, TRUE);
  cinfo.out_color_space = JCS_GRAYSCALE;
  (void)jpeg_start_decompress(&cinfo);
  out.width = static_cast<std::int32_t>(cinfo.output_width);
  out.height = static_cast<std::int32_t>(cinfo.output_height);
  out.data8.resize(static_cast<std::size_t>(cinfo.output_width) * cinfo.output_height);
  while (cinfo.output_scanline < cinfo.output_height) {
    JSAMPROW row = out.data8.data() + static_cast<std::size_t>(cinfo.output_scanline) * cinfo.output_width;
    (void)jpeg_read_scanlines(&cinfo, &row, 1);
  }
  (void)jpeg_finish_decompress(&cinfo);
  jpeg_destroy_decompress(&cinfo);
  return true;
}

}  // namespace

GrayImage read_jpeg_gray(const std::string& path) {
  const std::string bytes = read_text(path);
  if (bytes.empty()) throw std::runtime_error(path + ": empty file, not a JPEG");
  GrayImage image;
  ErrorManager e{};
  if (!decode(reinterpret_cast<const unsigned char*>(bytes.data()), static_cast<unsigned long>(bytes.size()), e,
              image)) {
    throw std::runtime_error(path + ": bad JPEG: " + e.message);
  }
  return image;
}

}  // namespace cairn::convert
