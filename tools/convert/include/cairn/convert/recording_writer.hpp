#pragma once
// Writing the parts of a recording directory (docs/recording-format.md) shared by every converter:
// recording.yaml, camera0/ (PGM frames + frames.csv), groundtruth.tum. Tools only: may allocate and throw.
#include <array>
#include <cstdint>
#include <filesystem>
#include <ostream>
#include <span>
#include <string>
#include <vector>

namespace cairn::convert {

struct CameraCalibration {
  std::int32_t width = 0;
  std::int32_t height = 0;
  double rate_hz = 0.0;
  std::string lens_model = "pinhole";   // pinhole | equidistant | omni
  double xi = 0.0;                      // omni only: the unified model's mirror parameter (written for omni)
  std::array<double, 4> intrinsics{};   // fx, fy, cx, cy (pixels)
  std::string distortion_model = "none";  // none | radtan (k1 k2 p1 p2) | equidistant (k1 k2 k3 k4)
  std::vector<double> distortion;
  std::array<double, 16> T_body_camera{1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1};  // row-major 4x4
};

struct RecordingDescription {
  std::string dataset;          // euroc | kitti
  std::string source;           // the folder converted
  std::string sequence;         // the dataset's own name for it, when known
  std::string body_frame;       // what "body" means in this recording
  std::string world_frame;      // the frame ground truth is expressed in
  std::string groundtruth_of;   // which frame's pose groundtruth.tum holds (body or camera0)
  CameraCalibration camera;
  std::string can_log;          // "can.log" when written, else empty
  std::string can_dbc;          // the DBC can.log is encoded with
  std::vector<std::string> can_messages;
  std::string notes;
  std::string writer = "cairn-convert";  // named in the file's header comment
  std::string extra_yaml;  // top-level blocks appended verbatim (cairn-sim's `rover:` provenance); must end in \n
};

// One pose of a trajectory: time in ns, position (m), Hamilton quaternion (w, x, y, z).
struct Pose {
  std::int64_t time_ns = 0;
  std::array<double, 3> p{};
  std::array<double, 4> q{1, 0, 0, 0};
};

// "seconds.nanoseconds" with 9 exact fraction digits (no floating-point rounding of large epochs).
[[nodiscard]] std::string format_seconds(std::int64_t ns);
// The shortest decimal that reads back as the same double.
[[nodiscard]] std::string format_double(double v);
// A unit quaternion (w, x, y, z) with w >= 0 from a rotation matrix (row-major 3x3), Shepperd's method.
[[nodiscard]] std::array<double, 4> quaternion_from_rotation(const std::array<double, 9>& r);

void write_recording_yaml(const std::filesystem::path& path, const RecordingDescription& d);
// TUM: "t x y z qx qy qz qw" with t in seconds, one pose a line, after a '#' header.
void write_tum(const std::filesystem::path& path, const std::vector<Pose>& poses);

// Writes camera0/ frames one at a time: NNNNNN.pgm named by index, frames.csv at finish().
class CameraWriter {
 public:
  CameraWriter(const std::filesystem::path& recording, std::ostream* progress, std::size_t total);
  // add_png is defined in camera_writer_png.cpp (cairn_convert, needs libpng); the rest of the writer is the
  // cairn_recording_writer library, which has no libpng.
  void add_png(std::int64_t time_ns, const std::string& png_path);
  void add_gray8(std::int64_t time_ns, std::int32_t width, std::int32_t height, std::span<const std::uint8_t> pixels);
  void finish();
  [[nodiscard]] std::size_t count() const noexcept { return times_.size(); }
  [[nodiscard]] std::int32_t width() const noexcept { return width_; }
  [[nodiscard]] std::int32_t height() const noexcept { return height_; }

 private:
  void check_next(std::int64_t time_ns, std::int32_t width, std::int32_t height, const std::string& what);
  [[nodiscard]] std::string next_name() const;
  void added(std::int64_t time_ns);

  std::filesystem::path dir_;
  std::ostream* progress_;
  std::size_t total_;
  std::vector<std::int64_t> times_;
  std::vector<std::string> names_;
  std::int32_t width_ = 0;
  std::int32_t height_ = 0;
};

// Reads a whole text file (throws with the path when it cannot).
[[nodiscard]] std::string read_text(const std::filesystem::path& path);
// Splits on any of `separators`, dropping empty fields.
[[nodiscard]] std::vector<std::string> split(const std::string& line, const char* separators);
[[nodiscard]] double to_double(const std::string& s, const std::string& where);
[[nodiscard]] std::int64_t to_int64(const std::string& s, const std::string& where);

}  // namespace cairn::convert
