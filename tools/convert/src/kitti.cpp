// KITTI odometry sequence → cairn recording. Layout: Geiger et al., "Are we ready for autonomous driving?",
// CVPR 2012, and the odometry devkit: poses.txt holds T_c0_ci (3x4 row-major) of the left grey camera.
#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

#include "cairn/convert/converters.hpp"
#include "cairn/convert/recording_writer.hpp"
#include "cairn/replay/recording.hpp"
#include "rotation3.hpp"

namespace cairn::convert {
namespace fs = std::filesystem;
namespace {

std::array<double, 4> read_intrinsics(const fs::path& src) {
  if (const fs::path k = src / "K.txt"; fs::exists(k)) {
    const auto rows = numeric_rows(k);
    if (rows.size() != 3 || rows[0].size() != 3 || rows[1].size() != 3) {
      throw std::runtime_error(k.string() + ": expected a 3x3 matrix");
    }
    return {rows[0][0], rows[1][1], rows[0][2], rows[1][2]};
  }
  const fs::path calib = src / "calib.txt";
  std::istringstream in(read_text(calib));
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("P0:", 0) != 0) continue;
    const auto f = split(line.substr(3), " \t\r");
    if (f.size() != 12) throw std::runtime_error(calib.string() + ": P0 needs 12 numbers");
    std::array<double, 12> p{};
    for (std::size_t i = 0; i < 12; ++i) p[i] = to_double(f[i], calib.string() + " P0");
    return {p[0], p[5], p[2], p[6]};
  }
  throw std::runtime_error(src.string() + ": neither K.txt nor calib.txt with a P0 line");
}

}  // namespace

ConvertSummary convert_kitti(const fs::path& src, const fs::path& dst, const ConvertOptions& options) {
  const fs::path images = src / "image_0";
  if (!fs::is_directory(images)) throw std::runtime_error(src.string() + ": not a KITTI sequence (no image_0/)");
  std::vector<fs::path> pngs;
  for (const auto& e : fs::directory_iterator(images)) {
    if (e.path().extension() == ".png") pngs.push_back(e.path());
  }
  std::sort(pngs.begin(), pngs.end());
  const auto time_rows = numeric_rows(src / "times.txt");
  if (time_rows.size() < pngs.size()) {
    throw std::runtime_error((src / "times.txt").string() + ": " + std::to_string(time_rows.size()) +
                             " times for " + std::to_string(pngs.size()) + " images");
  }
  std::size_t count = pngs.size();
  if (options.max_frames > 0 && count > options.max_frames) count = options.max_frames;
  std::vector<std::int64_t> times(count);
  for (std::size_t i = 0; i < count; ++i) times[i] = std::llround(time_rows[i].at(0) * 1e9);

  fs::create_directories(dst);
  std::ostream* log = options.progress;
  if (log != nullptr) *log << "cairn-convert kitti: " << src.string() << " -> " << dst.string() << "\n";
  CameraWriter writer(dst, log, count);
  for (std::size_t i = 0; i < count; ++i) writer.add_png(times[i], pngs[i].string());
  writer.finish();

  RecordingDescription d;
  d.dataset = "kitti";
  d.source = fs::absolute(src).string();
  d.sequence = src.filename().string();
  d.body_frame = "rover convention (x forward, y left, z up) at the optical centre of KITTI camera 0";
  d.world_frame = "the body frame at the first frame (so z is up as far as the car was level)";
  d.groundtruth_of = "body";
  d.camera.width = writer.width();
  d.camera.height = writer.height();
  d.camera.rate_hz = count > 1 ? static_cast<double>(count - 1) / (static_cast<double>(times.back() - times.front()) * 1e-9) : 0.0;
  d.camera.intrinsics = read_intrinsics(src);
  d.camera.distortion_model = "none";  // KITTI images are rectified
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) d.camera.T_body_camera[4 * r + c] = kR_body_camera[3 * r + c];
  d.notes = "KITTI poses.txt (camera 0 in camera 0 at frame 0) re-expressed as T_world_body = T_body_camera * P_i * T_camera_body";

  ConvertSummary summary;
  summary.frames = writer.count();
  if (const fs::path poses_txt = src / "poses.txt"; fs::exists(poses_txt)) {
    const auto rows = numeric_rows(poses_txt);
    std::vector<Pose> poses;
    const std::array<double, 9> r_cb = transpose(kR_body_camera);
    for (std::size_t i = 0; i < rows.size() && i < count; ++i) {
      if (rows[i].size() != 12) throw std::runtime_error(poses_txt.string() + ": pose " + std::to_string(i + 1) + " needs 12 numbers");
      const auto& m = rows[i];
      const std::array<double, 9> r_c0_ci{m[0], m[1], m[2], m[4], m[5], m[6], m[8], m[9], m[10]};
      const std::array<double, 3> t_c0_ci{m[3], m[7], m[11]};
      Pose p;
      p.time_ns = times[i];
      p.q = quaternion_from_rotation(multiply(multiply(kR_body_camera, r_c0_ci), r_cb));
      for (int r = 0; r < 3; ++r) {
        p.p[static_cast<std::size_t>(r)] = kR_body_camera[3 * r] * t_c0_ci[0] + kR_body_camera[3 * r + 1] * t_c0_ci[1] +
                                           kR_body_camera[3 * r + 2] * t_c0_ci[2];
      }
      poses.push_back(p);
    }
    write_tum(dst / replay::kGroundTruth, poses);
    summary.poses = poses.size();
  }
  if (log != nullptr) *log << "  groundtruth.tum: " << summary.poses << " poses\n";
  write_recording_yaml(dst / replay::kRecordingYaml, d);
  return summary;
}

}  // namespace cairn::convert
