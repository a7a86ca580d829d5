#include <charconv>
#include <cstring>
#include <exception>
#include <string>

#include "cairn/convert/converters.hpp"
#include "cairn/convert/real_data.hpp"

namespace cairn::convert {
namespace {

constexpr const char* kUsage =
    "usage: cairn-convert euroc|kitti|vamr SRC DST [--max-frames N] [--dbc PATH] [--fps F] [--quiet]\n"
    "  euroc  EuRoC ASL folder (mav0/cam0, mav0/imu0, groundtruth_tum.txt or state_groundtruth_estimate0)\n"
    "  kitti  KITTI odometry sequence (image_0/, times.txt, K.txt or calib.txt, poses.txt)\n"
    "  vamr   VAMR exercise-1 sequence (images/img_NNNN.jpg, K.txt, D.txt, poses.txt); --fps F sets the\n"
    "         frame rate the source does not give (default 30)\n"
    "  DST    the recording directory to write (docs/recording-format.md)\n"
    "       cairn-convert mrclam SRC_DIR ROBOT DST | victoria-park SRC_DIR DST  (--help of each)\n";

}  // namespace

int convert_main(int argc, const char* const* argv, std::ostream& out, std::ostream& err) {
  if (int status = 0; real_data_main(argc, argv, out, err, &status)) return status;
  std::string positional[3];
  int npos = 0;
  ConvertOptions options;
  options.progress = &out;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    if (arg == "--help" || arg == "-h") {
      out << kUsage;
      return 0;
    }
    if (arg == "--quiet") {
      options.progress = nullptr;
    } else if (arg == "--max-frames" || arg == "--dbc" || arg == "--fps") {
      if (i + 1 >= argc) {
        err << "cairn-convert: " << arg << " needs a value\n" << kUsage;
        return 2;
      }
      const std::string value = argv[++i];
      if (arg == "--dbc") {
        options.dbc = value;
      } else if (arg == "--fps") {
        const auto [end, ec] = std::from_chars(value.data(), value.data() + value.size(), options.fps);
        if (ec != std::errc{} || end != value.data() + value.size() || !(options.fps > 0.0) || options.fps > 1e6) {
          err << "cairn-convert: --fps expects a positive frame rate, got '" << value << "'\n";
          return 2;
        }
      } else {
        const auto [end, ec] = std::from_chars(value.data(), value.data() + value.size(), options.max_frames);
        if (ec != std::errc{} || end != value.data() + value.size() || options.max_frames == 0) {
          err << "cairn-convert: --max-frames expects a positive integer, got '" << value << "'\n";
          return 2;
        }
      }
    } else if (!arg.empty() && arg[0] == '-') {
      err << "cairn-convert: unknown option " << arg << "\n" << kUsage;
      return 2;
    } else if (npos < 3) {
      positional[npos++] = arg;
    } else {
      err << "cairn-convert: too many arguments\n" << kUsage;
      return 2;
    }
  }
  if (npos != 3 || (positional[0] != "euroc" && positional[0] != "kitti" && positional[0] != "vamr")) {
    err << kUsage;
    return 2;
  }
  if (options.fps > 0.0 && positional[0] != "vamr") {
    err << "cairn-convert: --fps applies to vamr only (" << positional[0] << " has its own frame times)\n";
    return 2;
  }
  try {
    const ConvertSummary s = positional[0] == "euroc"   ? convert_euroc(positional[1], positional[2], options)
                             : positional[0] == "kitti" ? convert_kitti(positional[1], positional[2], options)
                                                        : convert_vamr(positional[1], positional[2], options);
    if (options.progress != nullptr) {
      out << "cairn-convert: wrote " << s.frames << " frames, " << s.poses << " poses, " << s.can_frames
          << " CAN frames to " << positional[2] << "\n";
    }
    return 0;
  } catch (const std::exception& e) {
    err << "cairn-convert: " << e.what() << "\n";
    return 1;
  }
}

}  // namespace cairn::convert
