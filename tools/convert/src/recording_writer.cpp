#include "cairn/convert/recording_writer.hpp"

#include <charconv>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include "cairn/replay/pgm.hpp"
#include "cairn/replay/recording.hpp"

namespace cairn::convert {
namespace fs = std::filesystem;

std::string format_seconds(std::int64_t ns) {
  const bool negative = ns < 0;
  const std::uint64_t a = negative ? static_cast<std::uint64_t>(-(ns + 1)) + 1 : static_cast<std::uint64_t>(ns);
  char buf[40];
  std::snprintf(buf, sizeof(buf), "%s%llu.%09llu", negative ? "-" : "", static_cast<unsigned long long>(a / 1'000'000'000ULL),
                static_cast<unsigned long long>(a % 1'000'000'000ULL));
  return buf;
}

std::string format_double(double v) {
  char buf[64];
  const auto [end, ec] = std::to_chars(buf, buf + sizeof(buf), v);
  if (ec != std::errc{}) throw std::runtime_error("cannot format a number");
  return std::string(buf, end);
}

std::array<double, 4> quaternion_from_rotation(const std::array<double, 9>& r) {
  // Shepperd (1978): pivot on the largest of w, x, y, z to keep the square root away from zero.
  const double trace = r[0] + r[4] + r[8];
  std::array<double, 4> q{};  // w, x, y, z
  if (trace > r[0] && trace > r[4] && trace > r[8]) {
    const double s = 2.0 * std::sqrt(1.0 + trace);
    q = {0.25 * s, (r[7] - r[5]) / s, (r[2] - r[6]) / s, (r[3] - r[1]) / s};
  } else if (r[0] > r[4] && r[0] > r[8]) {
    const double s = 2.0 * std::sqrt(1.0 + r[0] - r[4] - r[8]);
    q = {(r[7] - r[5]) / s, 0.25 * s, (r[1] + r[3]) / s, (r[2] + r[6]) / s};
  } else if (r[4] > r[8]) {
    const double s = 2.0 * std::sqrt(1.0 + r[4] - r[0] - r[8]);
    q = {(r[2] - r[6]) / s, (r[1] + r[3]) / s, 0.25 * s, (r[5] + r[7]) / s};
  } else {
    const double s = 2.0 * std::sqrt(1.0 + r[8] - r[0] - r[4]);
    q = {(r[3] - r[1]) / s, (r[2] + r[6]) / s, (r[5] + r[7]) / s, 0.25 * s};
  }
  const double n = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
  const double sign = q[0] < 0 ? -1.0 : 1.0;  // q and -q are one rotation: pick w >= 0 so output is unique
  for (double& c : q) c *= sign / n;
  return q;
}

namespace {

std::string list(const double* v, std::size_t n) {
  std::string s = "[";
  for (std::size_t i = 0; i < n; ++i) {
    if (i > 0) s += ", ";
    s += format_double(v[i]);
  }
  return s + "]";
}

std::string quoted(const std::string& s) {
  std::string out = "\"";
  for (const char c : s) {
    if (c == '"' || c == '\\') out += '\\';
    out += c;
  }
  return out + "\"";
}

std::ofstream open_out(const fs::path& path) {
  std::ofstream out(path, std::ios::binary);
  if (!out) throw std::runtime_error(path.string() + ": cannot write");
  return out;
}

}  // namespace

void write_recording_yaml(const fs::path& path, const RecordingDescription& d) {
  std::ofstream out = open_out(path);
  const CameraCalibration& c = d.camera;
  out << "# cairn recording (docs/recording-format.md), written by " << d.writer << "\n"
      << "format: cairn-recording\n"
      << "version: 1\n"
      << "source:\n"
      << "  dataset: " << d.dataset << "\n"
      << "  path: " << quoted(d.source) << "\n"
      << "  sequence: " << quoted(d.sequence) << "\n"
      << "frames:\n"
      << "  body: " << quoted(d.body_frame) << "\n"
      << "  world: " << quoted(d.world_frame) << "\n";
  // A recording without a camera (a CAN-only capture) has no cameras block, one without truth no groundtruth.
  if (c.width > 0) {
    out << "cameras:\n"
        << "  camera0:\n"
        << "    directory: " << replay::kCameraDir << "\n"
        << "    image_size: [" << c.width << ", " << c.height << "]\n"
        << "    rate_hz: " << format_double(c.rate_hz) << "\n"
        << "    lens:\n"
        << "      model: " << c.lens_model << "\n"
        << "      intrinsics: " << list(c.intrinsics.data(), 4) << "  # fx, fy, cx, cy [px]\n";
    if (c.lens_model == "omni") out << "      xi: " << format_double(c.xi) << "  # Mei unified model\n";
    out << "      distortion_model: " << c.distortion_model << "\n"
        << "      distortion: " << list(c.distortion.data(), c.distortion.size()) << "\n"
        << "    # maps camera0 coordinates (z forward, x right, y down) into the body frame; row-major 4x4, metres\n"
        << "    T_body_camera: " << list(c.T_body_camera.data(), 16) << "\n";
  }
  if (!d.can_log.empty()) {
    out << "can:\n"
        << "  log: " << d.can_log << "\n"
        << "  dbc: " << quoted(d.can_dbc) << "\n"
        << "  messages: [";
    for (std::size_t i = 0; i < d.can_messages.size(); ++i) out << (i > 0 ? ", " : "") << d.can_messages[i];
    out << "]\n";
  }
  if (!d.groundtruth_of.empty()) {
    out << "groundtruth:\n"
        << "  file: " << replay::kGroundTruth << "\n"
        << "  pose_of: " << d.groundtruth_of << "\n"
        << "  format: tum  # t[s] x y z qx qy qz qw: pose of pose_of in the world frame\n";
  }
  if (!d.notes.empty()) out << "notes: " << quoted(d.notes) << "\n";
  out << d.extra_yaml;
  if (!out) throw std::runtime_error(path.string() + ": write failed");
}

void write_tum(const fs::path& path, const std::vector<Pose>& poses) {
  std::ofstream out = open_out(path);
  out << "# timestamp[s] tx ty tz qx qy qz qw\n";
  for (const Pose& p : poses) {
    out << format_seconds(p.time_ns) << ' ' << format_double(p.p[0]) << ' ' << format_double(p.p[1]) << ' '
        << format_double(p.p[2]) << ' ' << format_double(p.q[1]) << ' ' << format_double(p.q[2]) << ' '
        << format_double(p.q[3]) << ' ' << format_double(p.q[0]) << '\n';
  }
  if (!out) throw std::runtime_error(path.string() + ": write failed");
}

CameraWriter::CameraWriter(const fs::path& recording, std::ostream* progress, std::size_t total)
    : dir_(recording / replay::kCameraDir), progress_(progress), total_(total) {
  fs::create_directories(dir_);
}

void CameraWriter::add_gray8(std::int64_t time_ns, std::int32_t width, std::int32_t height,
                             std::span<const std::uint8_t> pixels) {
  check_next(time_ns, width, height, std::to_string(times_.size()));
  const std::string out = (dir_ / next_name()).string();
  if (!ok(replay::write_pgm8(out.c_str(), width, height, pixels))) throw std::runtime_error(out + ": cannot write PGM");
  added(time_ns);
}

void CameraWriter::check_next(std::int64_t time_ns, std::int32_t width, std::int32_t height, const std::string& what) {
  if (!times_.empty() && time_ns <= times_.back()) {
    throw std::runtime_error(what + ": timestamp " + std::to_string(time_ns) + " is not after the previous frame");
  }
  if (width_ == 0) {
    width_ = width;
    height_ = height;
  } else if (width != width_ || height != height_) {
    throw std::runtime_error(what + ": size differs from the first frame's");
  }
}

std::string CameraWriter::next_name() const {
  char name[32];
  std::snprintf(name, sizeof(name), "%06zu.pgm", times_.size());
  return name;
}

void CameraWriter::added(std::int64_t time_ns) {
  names_.push_back(next_name());
  times_.push_back(time_ns);
  if (progress_ != nullptr) {
    const std::size_t n = times_.size();
    const std::size_t step = total_ >= 20 ? total_ / 20 : 1;
    if (n % step == 0 || n == total_) *progress_ << "\r  camera0: " << n << "/" << total_ << " frames" << std::flush;
  }
}

void CameraWriter::finish() {
  std::ofstream out = open_out(dir_ / replay::kFramesCsv);
  out << "timestamp_ns,filename\n";
  for (std::size_t i = 0; i < times_.size(); ++i) out << times_[i] << ',' << names_[i] << '\n';
  if (!out) throw std::runtime_error((dir_ / replay::kFramesCsv).string() + ": write failed");
  if (progress_ != nullptr && !times_.empty()) *progress_ << "\n";
}

std::string read_text(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error(path.string() + ": cannot open");
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

std::vector<std::string> split(const std::string& line, const char* separators) {
  std::vector<std::string> out;
  std::size_t i = 0;
  while (i < line.size()) {
    const std::size_t j = line.find_first_of(separators, i);
    const std::size_t end = j == std::string::npos ? line.size() : j;
    if (end > i) out.push_back(line.substr(i, end - i));
    i = end + 1;
  }
  return out;
}

double to_double(const std::string& s, const std::string& where) {
  double v = 0;
  const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
  if (ec != std::errc{} || end != s.data() + s.size()) throw std::runtime_error(where + ": expected a number, got '" + s + "'");
  return v;
}

std::int64_t to_int64(const std::string& s, const std::string& where) {
  std::int64_t v = 0;
  const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
  if (ec != std::errc{} || end != s.data() + s.size()) throw std::runtime_error(where + ": expected an integer, got '" + s + "'");
  return v;
}

}  // namespace cairn::convert
