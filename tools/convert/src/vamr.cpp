// The UZH "Vision Algorithms for Mobile Robotics" exercise-1 sequence (a hand-held camera over a checkerboard)
// → cairn recording: images/img_NNNN.jpg, K.txt, D.txt (two radial terms on pixel offsets), poses.txt
// (world→camera axis-angle + translation per frame, from the board).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <stdexcept>
#include <system_error>

#include "cairn/convert/converters.hpp"
#include "cairn/convert/jpeg_reader.hpp"
#include "cairn/convert/recording_writer.hpp"
#include "cairn/replay/recording.hpp"
#include "rotation3.hpp"

namespace cairn::convert {
namespace fs = std::filesystem;
namespace {

constexpr double kDefaultFps = 30.0;  // the source gives no frame rate (a hand-held video)

// Rodrigues' formula: the rotation of angle |w| about w/|w| (row-major).
std::array<double, 9> rotation_from_axis_angle(const std::array<double, 3>& w) {
  const double theta = std::sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2]);
  if (theta < 1e-12) return {1, 0, 0, 0, 1, 0, 0, 0, 1};
  const double kx = w[0] / theta, ky = w[1] / theta, kz = w[2] / theta;
  const double s = std::sin(theta), c = std::cos(theta), v = 1.0 - c;
  return {c + kx * kx * v,      kx * ky * v - kz * s, kx * kz * v + ky * s,
          ky * kx * v + kz * s, c + ky * ky * v,      ky * kz * v - kx * s,
          kz * kx * v - ky * s, kz * ky * v + kx * s, c + kz * kz * v};
}

struct VamrSource {
  std::vector<fs::path> jpegs;
  std::array<double, 4> intrinsics{};
  std::array<double, 2> radial_px{};
  std::vector<std::array<double, 6>> poses;  // wx wy wz tx ty tz of T_camera_world
};

// Reads and checks every text input before anything is written, so that a malformed line leaves no output.
VamrSource read_source(const fs::path& src) {
  VamrSource s;
  const fs::path images = src / "images";
  if (!fs::is_directory(images)) throw std::runtime_error(src.string() + ": not a VAMR sequence (no images/)");
  for (const auto& e : fs::directory_iterator(images)) {
    if (e.path().extension() == ".jpg") s.jpegs.push_back(e.path());
  }
  std::sort(s.jpegs.begin(), s.jpegs.end());
  if (s.jpegs.empty()) throw std::runtime_error(images.string() + ": no .jpg frames");

  const fs::path k_txt = src / "K.txt";
  const auto k = numeric_lines(k_txt);
  if (k.size() != 3 || k[0].values.size() != 3 || k[1].values.size() != 3 || k[2].values.size() != 3) {
    throw std::runtime_error(k_txt.string() + ": expected a 3x3 matrix");
  }
  if (k[0].values[1] != 0.0 || k[1].values[0] != 0.0 || k[2].values != std::vector<double>{0.0, 0.0, 1.0}) {
    throw std::runtime_error(k_txt.string() + ": expected [fx 0 cx; 0 fy cy; 0 0 1] (no skew)");
  }
  s.intrinsics = {k[0].values[0], k[1].values[1], k[0].values[2], k[1].values[2]};

  const fs::path d_txt = src / "D.txt";
  const auto d = numeric_lines(d_txt);
  if (d.size() != 1 || d[0].values.size() != 2) {
    throw std::runtime_error(d_txt.string() + ": expected one line with two radial terms k1 k2 (1/px^2, 1/px^4)");
  }
  s.radial_px = {d[0].values[0], d[0].values[1]};

  const fs::path poses_txt = src / "poses.txt";
  for (const NumericRow& row : numeric_lines(poses_txt)) {
    if (row.values.size() != 6) {
      throw std::runtime_error(poses_txt.string() + ":" + std::to_string(row.line) +
                               ": expected 6 numbers (wx wy wz tx ty tz), got " + std::to_string(row.values.size()));
    }
    std::array<double, 6> p{};
    std::copy(row.values.begin(), row.values.end(), p.begin());
    s.poses.push_back(p);
  }
  if (s.poses.size() != s.jpegs.size()) {
    throw std::runtime_error(poses_txt.string() + ": " + std::to_string(s.poses.size()) + " poses for " +
                             std::to_string(s.jpegs.size()) + " images (one line per frame expected)");
  }
  return s;
}

// Removes what a failed conversion wrote, so that no directory is left that reads as a recording.
void remove_partial(const fs::path& dst, std::size_t frames_written) {
  std::error_code ec;
  fs::remove(dst / replay::kRecordingYaml, ec);
  fs::remove(dst / replay::kGroundTruth, ec);
  const fs::path camera = dst / replay::kCameraDir;
  fs::remove(camera / replay::kFramesCsv, ec);
  for (std::size_t i = 0; i < frames_written; ++i) {
    char name[32];
    std::snprintf(name, sizeof(name), "%06zu.pgm", i);
    fs::remove(camera / name, ec);
  }
  fs::remove(camera, ec);  // only when empty
}

}  // namespace

ConvertSummary convert_vamr(const fs::path& src, const fs::path& dst, const ConvertOptions& options) {
  const VamrSource source = read_source(src);
  const double fps = options.fps > 0.0 ? options.fps : kDefaultFps;
  std::size_t count = source.jpegs.size();
  if (options.max_frames > 0 && count > options.max_frames) count = options.max_frames;
  std::vector<std::int64_t> times(count);
  for (std::size_t i = 0; i < count; ++i) times[i] = std::llround(static_cast<double>(i) * 1e9 / fps);

  fs::create_directories(dst);
  // A recording is complete when recording.yaml is there; it is written last, and a stale one goes first.
  fs::remove(dst / replay::kRecordingYaml);
  std::ostream* log = options.progress;
  if (log != nullptr) *log << "cairn-convert vamr: " << src.string() << " -> " << dst.string() << "\n";
  ConvertSummary summary;
  std::size_t written = 0;
  try {
    CameraWriter writer(dst, log, count);
    for (std::size_t i = 0; i < count; ++i) {
      const GrayImage image = read_jpeg_gray(source.jpegs[i].string());
      writer.add_gray8(times[i], image.width, image.height, image.data8);
      written = writer.count();
    }
    writer.finish();
    summary.frames = writer.count();

    // Ground truth: T_world_camera = T_camera_world⁻¹, re-expressed for a rover-convention body at the camera
    // (T_world_body = T_world_camera · T_camera_body). The world is the board's frame (z = 0 on its plane).
    const std::array<double, 9> r_camera_body = transpose(kR_body_camera);
    std::vector<Pose> poses;
    for (std::size_t i = 0; i < count; ++i) {
      const auto& m = source.poses[i];
      const std::array<double, 9> r_world_camera = transpose(rotation_from_axis_angle({m[0], m[1], m[2]}));
      const std::array<double, 3> t = rotate(r_world_camera, {m[3], m[4], m[5]});
      Pose p;
      p.time_ns = times[i];
      p.p = {-t[0], -t[1], -t[2]};
      p.q = quaternion_from_rotation(multiply(r_world_camera, r_camera_body));
      poses.push_back(p);
    }
    write_tum(dst / replay::kGroundTruth, poses);
    summary.poses = poses.size();
    if (log != nullptr) *log << "  groundtruth.tum: " << summary.poses << " poses\n";

    RecordingDescription d;
    d.dataset = "vamr";
    d.source = fs::absolute(src).string();
    d.sequence = src.filename().string();
    d.body_frame = "rover convention (x forward, y left, z up) at the optical centre of the camera";
    d.world_frame = "the checkerboard (z = 0 on its plane, corners on a 4 cm grid from (0, 0) to (0.32, 0.20) m)";
    d.groundtruth_of = "body";
    d.camera.width = writer.width();
    d.camera.height = writer.height();
    d.camera.rate_hz = fps;
    d.camera.intrinsics = source.intrinsics;
    // D.txt's terms act on pixel offsets (r² in px²); with fx ≠ fy no radtan coefficients give that map exactly.
    d.camera.distortion_model = "radial-pixel";
    d.camera.distortion = {source.radial_px[0], source.radial_px[1]};
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) d.camera.T_body_camera[4 * r + c] = kR_body_camera[3 * r + c];
    d.notes = "VAMR exercise-1 frames; times are frame index / " + format_double(fps) +
              " fps (the source gives no rate); grey = the JPEG's luma channel (libjpeg JCS_GRAYSCALE); ground truth "
              "from the board (poses.txt, T_camera_world as axis-angle + translation) as T_world_body = "
              "T_camera_world^-1 * T_camera_body";
    write_recording_yaml(dst / replay::kRecordingYaml, d);
  } catch (...) {
    remove_partial(dst, written + 1);  // + the frame being written, if any
    throw;
  }
  return summary;
}

}  // namespace cairn::convert
