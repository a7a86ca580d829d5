// cairn-slam's camera mode: fsw/slam's FusionLoop (RoverSlam, the odometry tracker, the integrity monitor) with
// fsw/vision's front end over a recording, as fast as the host allows, without the executive
// (tools/slam/README.md). For evaluation and benchmarks: it writes TUM body poses at the camera frame times for
// cairn-eval. A ground tool: it allocates and throws; the flight pieces it drives (FeatureExtractor, FusionLoop,
// RoverSlam, OdometryTracker, IntegrityMonitor, FaultCamera) are the flight code itself.
#include <time.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "cairn/app/fsw_config.hpp"
#include "cairn/integrity/integrity_monitor.hpp"
#include "cairn/slam/fusion_loop.hpp"
#include "cairn/slam/pose_log.hpp"
#include "cairn/slam/rover_slam.hpp"
#include "cairn/eval/trajectory.hpp"
#include "cairn/fault/fault_camera.hpp"
#include "cairn/hal/camera.hpp"
#include "cairn/odometry/dbc.hpp"
#include "cairn/odometry/odometry_tracker.hpp"
#include "cairn/odometry/rover_samples.hpp"
#include "cairn/replay/candump_reader.hpp"
#include "cairn/replay/pgm.hpp"
#include "cairn/replay/recording.hpp"
#include "cairn/slam_cli/camera_config.hpp"
#include "cairn/slam_cli/visual_slam.hpp"
#include "cairn/vision/feature_extractor.hpp"
#include "cairn/vision/lens_models.hpp"

namespace fs = std::filesystem;
using namespace cairn;

namespace {

constexpr const char* kUsage =
    "camera mode (a recording with camera0/):\n"
    "  cairn-slam --recording DIR --out TRAJ.tum [--config FILE] [--set SECTION.KEY=VALUE]...\n"
    "             [--camera-from-config]\n"
    "             [--motion auto|odometry|gyro|cv] [--dead-reckoning] [--frames N]\n"
    "             [--black START_S:DURATION_S]... [--lost-reinit] [--no-relocalise] [--rho0 INV_M]\n"
    "             [--track-before-integrate FRAMES] [--frame-step K] [--reverse]\n"
    "             [--no-rigid] [--no-ransac] [--json] [--quiet]\n"
    "  (DIR may also come first without --recording; --tum is the same as --out. The settings are\n"
    "  config/camera.yaml's, or those of --config FILE when it declares format: cairn-camera-config; --set\n"
    "  overrides one of them (keys: config/camera.yaml). With any other --config FILE the run is cairn-fsw's:\n"
    "  its estimator, tracker and integrity settings, motion model and start pose, so that\n"
    "  cairn-fsw --replay DIR --trajectory FILE writes the same file. --frame-step K plays every K-th frame;\n"
    "  --reverse plays the frames backwards with mirrored times, camera-only, and writes the ground truth\n"
    "  mirrored the same way beside TRAJ as TRAJ-stem.groundtruth.tum for cairn-eval)\n";

// Usage errors exit 2, input errors 1 (as cairn-eval and cairn-convert).
struct UsageError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

enum class Motion { kAuto, kOdometry, kGyro, kConstantVelocity };

struct Args {
  fs::path recording;
  fs::path out;
  fs::path config;
  std::vector<std::string> sets;  // --set SECTION.KEY=VALUE, in order
  bool camera_from_config = false;
  Motion motion = Motion::kAuto;
  bool dead_reckoning = false;
  long frames = -1;
  long frame_step = 1;  // play frames 0, K, 2K, ... of the (prefixed, possibly reversed) sequence
  bool reverse = false;
  std::vector<fault::Window> black;
  bool lost_reinit = false;
  bool no_relocalise = false;
  double rho0 = 0.0;  // 0: the configuration's
  int tbi_frames = -1;  // -1: the configuration's (off)
  bool rigid = true;
  bool ransac = true;
  bool json = false;
  bool quiet = false;
};

double parse_number(const std::string& key, const std::string& v) {
  std::size_t used = 0;
  double x = 0.0;
  try {
    x = std::stod(v, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used != v.size() || !std::isfinite(x)) throw UsageError(key + ": not a number: '" + v + "'");
  return x;
}

Args parse_args(const std::vector<std::string>& args) {
  Args a;
  const std::size_t n = args.size();
  for (std::size_t i = 0; i < n; ++i) {
    const std::string k = args[i];
    auto next = [&]() -> std::string {
      if (i + 1 >= n) throw UsageError(k + " needs a value");
      return args[++i];
    };
    if (k == "--recording") {
      a.recording = next();
    } else if (i == 0 && !k.starts_with("-")) {
      a.recording = k;
    } else if (k == "--out" || k == "--tum") {
      a.out = next();
    } else if (k == "--config") {
      a.config = next();
    } else if (k == "--set") {
      a.sets.push_back(next());
    } else if (k == "--camera-from-config") {
      a.camera_from_config = true;
    } else if (k == "--motion") {
      const std::string m = next();
      if (m == "auto") a.motion = Motion::kAuto;
      else if (m == "odometry") a.motion = Motion::kOdometry;
      else if (m == "gyro") a.motion = Motion::kGyro;
      else if (m == "cv") a.motion = Motion::kConstantVelocity;
      else throw UsageError("--motion: expected auto, odometry, gyro or cv, got '" + m + "'");
    } else if (k == "--dead-reckoning") {
      a.dead_reckoning = true;
    } else if (k == "--frames") {
      const double n = parse_number(k, next());
      if (n < 1 || n != std::floor(n)) throw UsageError("--frames: expected a positive integer");
      a.frames = static_cast<long>(n);
    } else if (k == "--frame-step") {
      const std::string v = next();
      const double n = parse_number(k, v);
      if (n < 1 || n > 1e6 || n != std::floor(n)) throw UsageError("--frame-step: expected an integer K >= 1, got '" + v + "'");
      a.frame_step = static_cast<long>(n);
    } else if (k == "--reverse") {
      a.reverse = true;
    } else if (k == "--black") {
      const std::string v = next();
      const auto c = v.find(':');
      if (c == std::string::npos) throw UsageError("--black: expected START_S:DURATION_S, got '" + v + "'");
      fault::Window w{parse_number(k, v.substr(0, c)), parse_number(k, v.substr(c + 1))};
      if (w.start_s < 0 || !(w.duration_s > 0)) throw UsageError("--black: start >= 0 and duration > 0 expected");
      if (a.black.size() >= static_cast<std::size_t>(fault::kMaxWindows)) {
        throw UsageError("--black: at most " + std::to_string(fault::kMaxWindows) + " windows");
      }
      a.black.push_back(w);
    } else if (k == "--rho0") {
      a.rho0 = parse_number(k, next());
      if (!(a.rho0 > 0.0)) throw UsageError("--rho0: expected a positive inverse depth (1/m)");
    } else if (k == "--track-before-integrate") {
      const double n = parse_number(k, next());
      if (n < 0 || n > 100 || n != std::floor(n)) throw UsageError("--track-before-integrate: expected 0..100 frames");
      a.tbi_frames = static_cast<int>(n);
    } else if (k == "--lost-reinit") {
      a.lost_reinit = true;
    } else if (k == "--no-relocalise") {
      a.no_relocalise = true;
    } else if (k == "--no-rigid") {
      a.rigid = false;
    } else if (k == "--no-ransac") {
      a.ransac = false;
    } else if (k == "--json") {
      a.json = true;
    } else if (k == "--quiet") {
      a.quiet = true;
    } else if (k == "--help" || k == "-h") {
      std::cout << kUsage;
      std::exit(0);
    } else {
      throw UsageError("unknown argument '" + k + "'");
    }
  }
  if (a.recording.empty() || a.out.empty()) throw UsageError("a recording and --out are required");
  return a;
}

// ---- recording.yaml ----
struct Calibration {
  vision::LensParams lens;
  PointQuaternion eta_body_camera;
};

Calibration read_calibration(const fs::path& file) {
  YAML::Node rec;
  try {
    rec = YAML::LoadFile(file.string());
  } catch (const YAML::Exception& e) {
    throw std::runtime_error(file.string() + ": " + e.what());
  }
  const YAML::Node cam = rec["cameras"]["camera0"];
  if (!cam) throw std::runtime_error(file.string() + ": no cameras.camera0");
  try {
    Calibration c;
    vision::LensParams& p = c.lens;
    const YAML::Node lens = cam["lens"];
    const YAML::Node size = cam["image_size"];
    if (!lens || !size || size.size() != 2) throw std::runtime_error("cameras.camera0 needs lens and image_size [w, h]");
    p.width = size[0].as<int>();
    p.height = size[1].as<int>();
    const YAML::Node k = lens["intrinsics"];
    if (!k || k.size() != 4) throw std::runtime_error("lens.intrinsics needs fx, fy, cx, cy");
    p.fx = k[0].as<double>();
    p.fy = k[1].as<double>();
    p.cx = k[2].as<double>();
    p.cy = k[3].as<double>();
    const std::string model = lens["distortion_model"] ? lens["distortion_model"].as<std::string>() : "none";
    if (model == "equidistant") {
      p.kind = vision::LensKind::kKannalaBrandt;
    } else if (model == "none" || model == "radtan" || model == "radial-tangential") {
      p.kind = vision::LensKind::kPinholeRadTan;
    } else if (model == "radial-pixel") {
      p.kind = vision::LensKind::kPinholeRadialPixel;
    } else {
      throw std::runtime_error("lens.distortion_model '" + model +
                               "' is not supported (none, radtan, radial-pixel, equidistant)");
    }
    if (lens["model"] && lens["model"].as<std::string>() == "omni") {
      // The unified model's distortion is radtan (k1, k2, p1, p2) after the shift by xi.
      if (model != "none" && model != "radtan") throw std::runtime_error("an omni lens takes distortion_model none or radtan");
      if (!lens["xi"]) throw std::runtime_error("an omni lens needs xi");
      p.kind = vision::LensKind::kUnifiedOmni;
      p.xi = lens["xi"].as<double>();
    }
    if (lens["distortion"]) {
      for (std::size_t i = 0; i < lens["distortion"].size() && i < 5; ++i) p.distortion[i] = lens["distortion"][i].as<double>();
    }
    const YAML::Node t = cam["T_body_camera"];
    if (!t || t.size() != 16) throw std::runtime_error("T_body_camera needs 16 numbers (row-major 4x4)");
    std::array<double, 16> m{};
    for (std::size_t i = 0; i < 16; ++i) m[i] = t[i].as<double>();
    if (!app::pose_from_matrix(m, c.eta_body_camera)) throw std::runtime_error("T_body_camera is not a rigid transform");
    return c;
  } catch (const YAML::Exception& e) {
    throw std::runtime_error(file.string() + ": cameras.camera0: " + e.what());
  } catch (const std::runtime_error& e) {
    throw std::runtime_error(file.string() + ": " + e.what());
  }
}

struct FrameEntry {
  Timestamp t;
  std::string file;
};

std::vector<FrameEntry> read_frames_csv(const fs::path& file) {
  std::ifstream in(file);
  if (!in) throw std::runtime_error("cannot open " + file.string());
  std::vector<FrameEntry> out;
  std::string line;
  bool header = true;
  int n = 0;
  while (std::getline(in, line)) {
    ++n;
    if (line.empty() || line[0] == '#') continue;
    if (header) {
      header = false;
      continue;
    }
    const auto c = line.find(',');
    std::size_t used = 0;
    long long ns = 0;
    try {
      ns = std::stoll(line.substr(0, c), &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (c == std::string::npos || used != c) throw std::runtime_error(file.string() + ":" + std::to_string(n) + ": expected t_ns,file");
    const Timestamp t = Timestamp::from_ns(ns);
    if (!out.empty() && !(out.back().t < t)) throw std::runtime_error(file.string() + ":" + std::to_string(n) + ": times must increase");
    std::string name = line.substr(c + 1);
    while (!name.empty() && (name.back() == '\r' || name.back() == ' ')) name.pop_back();
    out.push_back({t, name});
  }
  if (out.empty()) throw std::runtime_error(file.string() + ": no frames");
  return out;
}

struct CanSample {
  Timestamp t;
  odometry::RoverSample s;
};

struct CanLog {
  std::vector<CanSample> samples;
  std::size_t wheel = 0;
  std::size_t gyro = 0;
  std::size_t undecoded = 0;   // no rover sensor message (other traffic), or refused by the validator
  std::size_t refused = 0;     // of those, refused by the validator (length, checksum, counter)
  std::size_t malformed = 0;   // lines no candump parser reads
  std::uint64_t first_malformed_line = 0;
};

CanLog read_can(const fs::path& file, const fs::path& dbc) {
  CanLog log;
  if (!fs::exists(file)) return log;
  auto tables = std::make_unique<odometry::DbcTables>();
  odometry::DbcParseError dbc_error;
  if (!ok(odometry::load_dbc(dbc.string().c_str(), *tables, dbc_error))) throw std::runtime_error("cannot load " + dbc.string());
  auto decoder = std::make_unique<odometry::RoverFrameDecoder>();
  if (!ok(decoder->init(*tables))) throw std::runtime_error(dbc.string() + ": the rover decoder rejects it");
  replay::CandumpReader reader;
  if (!ok(reader.open(file.string().c_str()))) throw std::runtime_error("cannot open " + file.string());
  for (;;) {
    hal::CanFrame frame;
    candump::IfaceName iface;
    const Status st = reader.next(frame, iface, 4096);
    if (st == Status::kWouldBlock) continue;
    if (st == Status::kEmpty) break;
    if (!ok(st)) throw std::runtime_error(file.string() + ": read error (" + to_string(st) + ")");
    odometry::RoverSample s;
    if (const Status d = decoder->decode(frame, s); !ok(d)) {
      ++log.undecoded;
      if (d == Status::kInvalidInput) ++log.refused;
      continue;
    }
    if (s.kind == odometry::SampleKind::kWheel) {
      log.samples.push_back({s.wheel.time, s});
      ++log.wheel;
    } else if (s.kind == odometry::SampleKind::kGyro) {
      log.samples.push_back({s.gyro.time, s});
      ++log.gyro;
    }
  }
  log.malformed = reader.malformed().count;
  if (log.malformed > 0) log.first_malformed_line = reader.malformed().reported()[0];
  std::stable_sort(log.samples.begin(), log.samples.end(), [](const CanSample& x, const CanSample& y) { return x.t < y.t; });
  return log;
}

// The recording's frames as a hal::Camera, one per acquire_latest in file order (no clock: as fast as possible),
// so that drivers/fault's FaultCamera can sit between it and the front end exactly as on the rover.
class SequenceCamera final : public hal::Camera {
 public:
  SequenceCamera(fs::path dir, std::vector<FrameEntry> frames, int width, int height)
      : dir_(std::move(dir)), frames_(std::move(frames)), width_(width), height_(height),
        pixels_(static_cast<std::size_t>(width) * static_cast<std::size_t>(height)), scratch_(pixels_.size() * 2) {}
  Status start() noexcept override { return Status::kOk; }
  Status stop() noexcept override { return Status::kOk; }
  Status acquire_latest(hal::CameraFrame& out) noexcept override {
    if (next_ >= frames_.size()) return Status::kEmpty;
    const FrameEntry& f = frames_[next_];
    const fs::path img = dir_ / f.file;
    replay::PgmInfo info;
    const Status s = replay::read_pgm(img.string().c_str(), width_, height_, pixels_, scratch_, info);
    ++next_;
    if (!ok(s) || info.width != width_ || info.height != height_) {
      last_error_ = img.string() + ": " +
                    (ok(s) ? std::string("size differs from recording.yaml's image_size")
                           : std::string("cannot read as an 8/16-bit PGM of at most ") + std::to_string(width_) + "x" +
                                 std::to_string(height_) + " (" + to_string(s) + ")");
      ++counters_.incomplete;
      return Status::kInvalidInput;
    }
    ++counters_.frames;
    out.handle = 0;
    out.time = f.t;
    out.sequence = next_ - 1;
    out.image = hal::ImageView{pixels_.data(), info.width, info.height, info.width};
    return Status::kOk;
  }
  Status release(std::uint32_t) noexcept override { return Status::kOk; }
  hal::CameraCounters counters() const noexcept override { return counters_; }
  [[nodiscard]] const std::string& last_error() const { return last_error_; }
  [[nodiscard]] std::size_t index() const { return next_; }

 private:
  fs::path dir_;
  std::vector<FrameEntry> frames_;
  int width_;
  int height_;
  std::vector<std::uint8_t> pixels_;
  std::vector<std::uint8_t> scratch_;
  std::size_t next_ = 0;
  hal::CameraCounters counters_{};
  std::string last_error_;
};

// Thread CPU time: the development machine is shared, so wall time per frame depends on the other jobs.
double cpu_ms() {
  timespec ts{};
  ::clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) * 1e3 + static_cast<double>(ts.tv_nsec) * 1e-6;
}

const char* motion_name(Motion m) {
  switch (m) {
    case Motion::kOdometry: return "odometry";
    case Motion::kGyro: return "gyro";
    case Motion::kConstantVelocity: return "cv";
    default: return "auto";
  }
}

int run(const Args& a) {
  if (!fs::is_directory(a.recording)) throw std::runtime_error(a.recording.string() + ": not a directory");
  const fs::path rec_yaml = a.recording / "recording.yaml";
  if (!fs::exists(rec_yaml)) throw std::runtime_error(rec_yaml.string() + ": missing (not a cairn recording?)");

  // Configuration: cairn-fsw's file when given, else the camera settings (config/camera.yaml or --config's).
  std::optional<app::FswConfig> fsw;
  std::optional<slam_cli::CameraSettings> settings;
  if (a.config.empty() || slam_cli::is_camera_config(a.config)) {
    settings = slam_cli::read_camera_settings(a.config.empty() ? slam_cli::default_camera_config() : a.config, a.sets);
  } else if (!a.sets.empty()) {
    throw UsageError("--set: applies to the camera settings (config/camera.yaml), not to cairn-fsw's " + a.config.string());
  } else {
    fsw.emplace();
    std::string error;
    if (!app::load_fsw_config(a.config.string(), *fsw, error)) throw std::runtime_error(error);
  }
  // With --camera-from-config the recording's own calibration is neither needed nor read.
  Calibration cal = fsw && a.camera_from_config ? Calibration{} : read_calibration(rec_yaml);
  if (fsw && a.camera_from_config) {
    cal.lens = fsw->camera.lens;
    cal.eta_body_camera = fsw->camera.eta_body_camera;
  }
  vision::LensStorage lens;
  if (!ok(vision::make_lens(cal.lens, lens))) throw std::runtime_error(rec_yaml.string() + ": invalid lens parameters");

  std::vector<FrameEntry> frames = read_frames_csv(a.recording / "camera0" / "frames.csv");
  if (a.frames > 0 && static_cast<std::size_t>(a.frames) < frames.size()) frames.resize(static_cast<std::size_t>(a.frames));

  const fs::path dbc = fsw ? fs::path(fsw->can.dbc_path) : fs::path(CAIRN_SOURCE_DIR) / "config" / "rover.dbc";
  const CanLog can = read_can(a.recording / "can.log", dbc);
  Motion motion = a.motion;
  if (motion == Motion::kAuto && fsw) {
    // cairn-fsw's configuration says how it predicts: the same run as cairn-fsw --replay.
    motion = fsw->estimator.motion == slam::RoverMotion::kConstantVelocity ? Motion::kConstantVelocity : Motion::kOdometry;
  } else if (motion == Motion::kAuto) {
    motion = can.wheel > 0 ? Motion::kOdometry : can.gyro > 0 ? Motion::kGyro : Motion::kConstantVelocity;
  }
  if (motion == Motion::kOdometry && can.wheel == 0) throw std::runtime_error("--motion odometry: can.log has no wheel frames");
  if (motion == Motion::kGyro && can.gyro == 0) throw std::runtime_error("--motion gyro: can.log has no gyro frames");

  // --reverse, then --frame-step: which frames are played, and on what timeline. Mirrored times
  // t' = t_first + t_last - t keep the timeline increasing and its span unchanged.
  const Timestamp t_first = frames.front().t;
  const Timestamp t_last = frames.back().t;
  const auto mirror = [&](Timestamp t) { return Timestamp::from_ns(t_first.ns + t_last.ns - t.ns); };
  if (a.reverse) {
    if (motion != Motion::kConstantVelocity) {
      // Wheel and gyro samples would have to be negated and re-timed, and the tracker's fusion horizon reversed.
      throw UsageError(std::string("--reverse: the recording's CAN odometry (motion ") + motion_name(motion) +
                       ") cannot be played backwards; --reverse is camera-only (--motion cv)");
    }
    std::reverse(frames.begin(), frames.end());
    for (FrameEntry& f : frames) f.t = mirror(f.t);
  }
  if (a.frame_step > 1) {
    std::vector<FrameEntry> kept;
    for (std::size_t i = 0; i < frames.size(); i += static_cast<std::size_t>(a.frame_step)) kept.push_back(frames[i]);
    frames.swap(kept);
  }

  slam::RoverSlamConfig cfg;
  odometry::OdometryTrackerConfig tcfg;
  vision::ExtractorConfig xcfg;
  if (fsw) {
    cfg = fsw->estimator;
    tcfg = fsw->odometry;
    xcfg = fsw->features;
  } else {
    const slam_cli::CameraMotion m = motion == Motion::kConstantVelocity ? slam_cli::CameraMotion::kConstantVelocity
                                     : motion == Motion::kGyro          ? slam_cli::CameraMotion::kGyro
                                                                        : slam_cli::CameraMotion::kOdometry;
    slam_cli::apply_camera_settings(*settings, m, cfg, xcfg);
  }
  xcfg.max_width = cal.lens.width;
  xcfg.max_height = cal.lens.height;
  if (motion == Motion::kGyro) tcfg.use_wheels = false;
  if (motion == Motion::kConstantVelocity) cfg.motion = slam::RoverMotion::kConstantVelocity;
  if (a.rho0 > 0.0) cfg.estimator.rho0 = a.rho0;
  cfg.vision_enabled = !a.dead_reckoning && (!fsw || fsw->estimator.vision_enabled);
  cfg.rigid_bodies = cfg.rigid_bodies && a.rigid;
  cfg.ransac = cfg.ransac && a.ransac;
  cfg.lost_reinitialise = cfg.lost_reinitialise || a.lost_reinit;
  cfg.lost_relocalise = cfg.lost_relocalise && !a.no_relocalise;
  if (a.tbi_frames >= 0) cfg.tbi_frames = a.tbi_frames;

  // Start pose: the ground truth's first pose when there is one (the map frame is the start; alignment follows).
  const eval::LoadResult gt = eval::read_tum((a.recording / "groundtruth.tum").string());
  // Under --reverse the ground truth of the played span, mirrored as the frames are: the start pose and the
  // file cairn-eval scores against.
  eval::Trajectory gt_mirrored;
  if (a.reverse && gt.ok()) {
    for (auto it = gt.trajectory.rbegin(); it != gt.trajectory.rend(); ++it) {
      if (it->t < t_first || t_last < it->t) continue;
      gt_mirrored.push_back(*it);
      gt_mirrored.back().t = mirror(it->t);
    }
  }
  const eval::Trajectory& gt_played = a.reverse ? gt_mirrored : gt.trajectory;
  if (fsw) {
    // cairn-fsw's initial_pose, as cairn-fsw starts.
  } else if (gt.ok() && !gt_played.empty()) {
    const Eigen::Quaterniond q(gt_played.front().rotation);
    for (int i = 0; i < 3; ++i) cfg.estimator.x0[static_cast<std::size_t>(i)] = gt_played.front().position[i];
    cfg.estimator.x0[3] = q.w();
    cfg.estimator.x0[4] = q.x();
    cfg.estimator.x0[5] = q.y();
    cfg.estimator.x0[6] = q.z();
  } else {
    cfg.estimator.x0.fill(0.0);
    cfg.estimator.x0[3] = 1.0;
  }
  for (int i = 7; i < 16; ++i) cfg.estimator.x0[static_cast<std::size_t>(i)] = 0.0;

  auto slam = std::make_unique<slam::RoverSlam>();
  if (const Status s = slam->init(cfg, *lens.get(), cal.eta_body_camera); !ok(s)) {
    throw std::runtime_error(std::string("RoverSlam rejects the configuration: ") + to_string(s));
  }
  odometry::OdometryTracker tracker;
  if (!ok(tracker.init(tcfg))) throw std::runtime_error("odometry tracker rejects the configuration");
  integrity::IntegrityMonitor monitor;
  if (!monitor.configure(fsw ? fsw->integrity : integrity::IntegrityConfig{}, cfg.noise)) {
    throw std::runtime_error("integrity monitor rejects the configuration");
  }
  slam::FusionLoop fusion(*slam, tracker, monitor);
  slam::PoseLog poses;
  if (!ok(poses.init(frames.size()))) throw std::runtime_error("the recording holds no frame");
  auto extractor = std::make_unique<vision::FeatureExtractor>();
  if (!ok(extractor->init(xcfg))) {
    throw std::runtime_error("feature extractor rejects the configuration (image " + std::to_string(xcfg.max_width) + "x" +
                             std::to_string(xcfg.max_height) + ", " + std::to_string(xcfg.levels) + " levels, grid " +
                             std::to_string(xcfg.grid_cols) + "x" + std::to_string(xcfg.grid_rows) + ")");
  }
  auto features = std::make_unique<vision::FeatureFrame>();

  SequenceCamera source(a.recording / "camera0", frames, cal.lens.width, cal.lens.height);
  fault::CameraFaultPlan plan;
  for (std::size_t i = 0; i < a.black.size(); ++i) plan.black[i] = a.black[i];
  fault::FaultCamera camera(source, plan);
  if (!ok(camera.init(2, cal.lens.width, cal.lens.height))) throw std::runtime_error("fault camera init");
  camera.set_origin(frames.front().t);

  if (!a.quiet) {
    std::fprintf(stderr, "cairn-slam: %s, %zu frames %dx%d, motion %s%s (CAN: %zu wheel, %zu gyro samples)\n",
                 a.recording.string().c_str(), frames.size(), cal.lens.width, cal.lens.height, motion_name(motion),
                 cfg.vision_enabled ? "" : ", dead reckoning", can.wheel, can.gyro);
  }

  std::size_t ci = 0;
  double extract_ms = 0.0, slam_ms = 0.0, max_frame_ms = 0.0, cpu_extract_ms = 0.0, cpu_slam_ms = 0.0;
  std::uint64_t feature_sum = 0, tracked_frames = 0, skipped = 0, bad_frames = 0;
  std::string first_bad_frame;
  // The samples cairn-fsw's tracker holds when it fuses a frame: everything up to a fusion horizon past it.
  const auto push_until = [&](Timestamp t) {
    while (ci < can.samples.size() && can.samples[ci].t <= t) {
      if (can.samples[ci].s.kind == odometry::SampleKind::kWheel) (void)tracker.push(can.samples[ci].s.wheel);
      else (void)tracker.push(can.samples[ci].s.gyro);
      ++ci;
    }
  };
  bool started = false;
  const std::size_t progress_step = std::max<std::size_t>(1, frames.size() / 20);
  const auto wall0 = std::chrono::steady_clock::now();
  for (std::size_t f = 0; f < frames.size(); ++f) {
    hal::CameraFrame frame;
    const Status cs = camera.acquire_latest(frame);
    if (cs == Status::kInvalidInput) {
      // As cairn-fsw does: a frame that cannot be read is counted, the first one named, and the run goes on.
      if (bad_frames++ == 0) first_bad_frame = source.last_error();
      continue;
    }
    if (!ok(cs)) {
      ++skipped;
      continue;
    }
    const Timestamp tf = frame.time;
    if (!started) {
      // cairn-fsw's timeline starts where its replay clock does: the recording's first line, CAN or camera.
      const Result<Timestamp> t0 = replay::recording_start(a.recording.string());
      fusion.start(t0.ok() ? t0.value() : tf);
      started = true;
    }
    if (motion != Motion::kConstantVelocity) push_until(tf + tcfg.fusion_horizon);
    const double c0 = cpu_ms();
    const auto t0 = std::chrono::steady_clock::now();
    (void)extractor->extract(frame.image, *features);
    const auto t1 = std::chrono::steady_clock::now();
    const double c1 = cpu_ms();
    fusion.fuse_frame(tf, *features);
    (void)fusion.check_integrity(tf);
    const auto t2 = std::chrono::steady_clock::now();
    const double c2 = cpu_ms();
    cpu_extract_ms += c1 - c0;
    cpu_slam_ms += c2 - c1;
    (void)camera.release(frame.handle);
    const double xm = std::chrono::duration<double, std::milli>(t1 - t0).count();
    const double sm = std::chrono::duration<double, std::milli>(t2 - t1).count();
    extract_ms += xm;
    slam_ms += sm;
    max_frame_ms = std::max(max_frame_ms, xm + sm);
    feature_sum += static_cast<std::uint64_t>(features->count);
    const slam::RoverPoseEstimate e = slam->estimate();
    const slam::RoverSlamHealth& h = slam->health();
    tracked_frames += (cfg.vision_enabled && !h.lost && h.last_accepted >= static_cast<std::uint32_t>(cfg.lost_min_matches)) ? 1 : 0;
    poses.push(tf, e.eta_map_body);
    if (!a.quiet && (f % progress_step == 0 || f + 1 == frames.size())) {
      const auto& eh = slam->estimator().health();
      std::fprintf(stderr,
                   "frame %zu/%zu (%3.0f%%) t %.2f s  pos %.2f %.2f %.2f  %s  features %d matched %u accepted %u  "
                   "landmarks ID %d XYZ %d RB %d  %.1f ms\n",
                   f + 1, frames.size(), 100.0 * static_cast<double>(f + 1) / static_cast<double>(frames.size()),
                   (tf - frames.front().t).seconds_f(), e.eta_map_body.t.x(), e.eta_map_body.t.y(), e.eta_map_body.t.z(),
                   h.lost ? "LOST" : "ok  ", features->count, h.last_associations, h.last_accepted,
                   eh.landmarks_by_type[0], eh.landmarks_by_type[1], eh.landmarks_by_type[2], xm + sm);
    }
  }
  const double wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  if (poses.size() == 0) throw std::runtime_error("no frame was processed");
  if (!poses.write_tum(a.out.string())) throw std::runtime_error("cannot write " + a.out.string());
  std::string gt_out;
  if (a.reverse && !gt_mirrored.empty()) {
    gt_out = (a.out.parent_path() / (a.out.stem().string() + ".groundtruth.tum")).string();
    if (gt_out == a.out.string() || !eval::write_tum(gt_out, gt_mirrored)) throw std::runtime_error("cannot write " + gt_out);
  }

  const auto& h = slam->health();
  const auto& eh = slam->estimator().health();
  const double n = static_cast<double>(poses.size());
  // Inputs dropped on the way in, by reason (the names of cairn-fsw's exit line and cairn-ground's summary).
  const std::uint64_t can_rejected = can.malformed + can.refused + tracker.counters().late_dropped +
                                     tracker.counters().duplicates + tracker.counters().invalid +
                                     tracker.counters().overflow;
  const std::uint64_t rejected_inputs = can_rejected + bad_frames + h.rejected_inputs + eh.rejected_inputs;
  if (bad_frames > 0) {
    std::fprintf(stderr, "cairn-slam: warning: %llu camera frames could not be read and were left out (the first: %s)\n",
                 static_cast<unsigned long long>(bad_frames), first_bad_frame.c_str());
  }
  if (can.malformed > 0) {
    std::fprintf(stderr, "cairn-slam: warning: %llu CAN lines were malformed and left out (the first: %s:%llu)\n",
                 static_cast<unsigned long long>(can.malformed), (a.recording / "can.log").string().c_str(),
                 static_cast<unsigned long long>(can.first_malformed_line));
  }
  if (can.refused > 0) {
    std::fprintf(stderr, "cairn-slam: warning: %llu CAN frames were refused by the frame validator (length, checksum "
                 "or rolling counter)\n", static_cast<unsigned long long>(can.refused));
  }
  const double match_rate = h.predicted_in_view > 0 ? static_cast<double>(h.associations) / static_cast<double>(h.predicted_in_view) : 0.0;
  char buf[4096];
  std::snprintf(buf, sizeof buf,
                "{\"frames\": %zu, \"frame_step\": %ld, \"reverse\": %s, \"first_frame\": \"%s\", "
                "\"groundtruth_mirrored\": \"%s\", \"frames_tracked\": %llu, \"motion\": \"%s\", \"vision\": %s, "
                "\"extract_ms_mean\": %.3f, \"slam_ms_mean\": %.3f, \"ms_per_frame\": %.3f, \"frame_ms_max\": %.3f, "
                "\"cpu_extract_ms_mean\": %.3f, \"cpu_slam_ms_mean\": %.3f, \"cpu_ms_per_frame\": %.3f, "
                "\"wall_s\": %.2f, \"features_mean\": %.1f, \"associations_mean\": %.1f, \"match_rate\": %.3f, "
                "\"landmarks_created\": %llu, \"landmarks_id\": %d, \"landmarks_xyz\": %d, \"landmarks_rigid\": %d, "
                "\"rigid_bodies_created\": %llu, \"virtual_observations\": %llu, \"ransac_rejected\": %llu, "
                "\"gated\": %llu, \"evicted\": %llu, \"faults\": %llu, \"nis_mean\": %.3f, \"lost\": %s, "
                "\"frames_lost\": %llu, \"lost_events\": %llu, \"recoveries\": %llu, \"map_reinitialisations\": %llu, "
                "\"relocalisation_attempts\": %llu, \"relocalisations\": %llu, \"relocalisations_confirmed\": %llu, "
                "\"lost_matches_refused\": %llu, \"last_relocalisation_points\": %u, "
                "\"last_relocalisation_matches\": %u, \"last_relocalisation_inliers\": %u, "
                "\"black_frames\": %llu, \"skipped_frames\": %llu, \"predicted_in_view\": %llu, \"empty_gates\": %llu, "
                "\"ambiguous\": %llu, \"conflicts\": %llu, \"candidates_started\": %llu, \"candidates_promoted\": %llu, "
                "\"camera_drops\": 0, \"camera_bad_frames\": %llu, \"can_rejected\": %llu, \"rejected_inputs\": %llu, "
                "\"mirrored_removed\": %llu, \"mirrored_max\": %d, \"covariance_repairs\": %llu, "
                "\"depth_prior_from_map\": %llu, \"last_depth_rho0\": %.4f, \"last_depth_sigma_rho\": %.4f}",
                poses.size(), a.frame_step, a.reverse ? "true" : "false", frames.front().file.c_str(), gt_out.c_str(),
                (unsigned long long)tracked_frames, motion_name(motion), cfg.vision_enabled ? "true" : "false",
                extract_ms / n, slam_ms / n, (extract_ms + slam_ms) / n, max_frame_ms, cpu_extract_ms / n,
                cpu_slam_ms / n, (cpu_extract_ms + cpu_slam_ms) / n, wall_s,
                static_cast<double>(feature_sum) / n, static_cast<double>(h.associations) / n, match_rate,
                (unsigned long long)h.landmarks_created, eh.landmarks_by_type[0], eh.landmarks_by_type[1],
                eh.landmarks_by_type[2], (unsigned long long)h.rigid_bodies_created,
                (unsigned long long)h.virtual_observations, (unsigned long long)h.ransac_rejected,
                (unsigned long long)h.gated, (unsigned long long)h.evicted, (unsigned long long)eh.faults, eh.nis_mean,
                h.lost ? "true" : "false", (unsigned long long)h.frames_lost, (unsigned long long)h.lost_events,
                (unsigned long long)h.recoveries, (unsigned long long)h.map_reinitialisations,
                (unsigned long long)h.relocalisation_attempts, (unsigned long long)h.relocalisations,
                (unsigned long long)h.relocalisations_confirmed, (unsigned long long)h.lost_matches_refused,
                h.last_relocalisation_points, h.last_relocalisation_matches, h.last_relocalisation_inliers,
                (unsigned long long)camera.fault_counters().black, (unsigned long long)skipped,
                (unsigned long long)h.predicted_in_view, (unsigned long long)h.association.empty_gates,
                (unsigned long long)h.association.ambiguous, (unsigned long long)h.association.conflicts,
                (unsigned long long)h.candidates_started, (unsigned long long)h.candidates_promoted,
                (unsigned long long)bad_frames, (unsigned long long)can_rejected, (unsigned long long)rejected_inputs,
                (unsigned long long)eh.mirrored_removed, eh.mirrored_max, (unsigned long long)eh.covariance_repairs,
                (unsigned long long)h.depth_prior_from_map, h.last_depth_rho0, h.last_depth_sigma_rho);
  if (a.json) {
    std::printf("%s\n", buf);
  } else {
    std::printf("frames        : %zu (%llu tracked, %llu lost, %llu black)\n", poses.size(), (unsigned long long)tracked_frames,
                (unsigned long long)h.frames_lost, (unsigned long long)camera.fault_counters().black);
    std::printf("motion        : %s%s\n", motion_name(motion), cfg.vision_enabled ? "" : " (dead reckoning)");
    std::printf("time per frame: %.2f ms wall (extract %.2f + slam %.2f, max %.1f); %.2f ms thread CPU (%.2f + %.2f)\n",
                (extract_ms + slam_ms) / n, extract_ms / n, slam_ms / n, max_frame_ms,
                (cpu_extract_ms + cpu_slam_ms) / n, cpu_extract_ms / n, cpu_slam_ms / n);
    std::printf("features/frame: %.1f, matched/frame %.1f, match rate %.3f\n", static_cast<double>(feature_sum) / n,
                static_cast<double>(h.associations) / n, match_rate);
    std::printf("landmarks     : %d ID, %d XYZ, %d rigid bodies at the end; %llu created\n", eh.landmarks_by_type[0],
                eh.landmarks_by_type[1], eh.landmarks_by_type[2], (unsigned long long)h.landmarks_created);
    if (h.lost_events > 0) {
      std::printf("lost mode     : %llu lost, %llu recovered; relocalisation %llu tried, %llu pose set, %llu confirmed "
                  "the prediction; %llu map rebuilds\n",
                  (unsigned long long)h.lost_events, (unsigned long long)h.recoveries,
                  (unsigned long long)h.relocalisation_attempts, (unsigned long long)h.relocalisations,
                  (unsigned long long)h.relocalisations_confirmed, (unsigned long long)h.map_reinitialisations);
    }
    std::printf("inputs dropped: camera_drops=0 camera_bad_frames=%llu can_rejected=%llu rejected_inputs=%llu\n",
                (unsigned long long)bad_frames, (unsigned long long)can_rejected, (unsigned long long)rejected_inputs);
    std::printf("covariance    : %llu mirrored landmarks removed (at most %d at once), %llu repairs\n",
                (unsigned long long)eh.mirrored_removed, eh.mirrored_max, (unsigned long long)eh.covariance_repairs);
    std::printf("depth prior   : %llu frames' new points from the map in view (last %.3f +- %.3f 1/m)\n",
                (unsigned long long)h.depth_prior_from_map, h.last_depth_rho0, h.last_depth_sigma_rho);
    std::printf("written       : %s\n", a.out.string().c_str());
    if (a.frame_step > 1 || a.reverse) {
      std::printf("played        : frame step %ld%s, first frame %s\n", a.frame_step, a.reverse ? ", reversed (mirrored times)" : "",
                  frames.front().file.c_str());
    }
    if (!gt_out.empty()) std::printf("ground truth  : %s (mirrored as the frames)\n", gt_out.c_str());
  }
  return 0;
}

}  // namespace

namespace cairn::slam_cli {

int visual_usage(std::ostream& out) {
  out << kUsage;
  return 2;
}

int visual_command(const char* prog, const std::vector<std::string>& args) {
  try {
    return run(parse_args(args));
  } catch (const UsageError& e) {
    std::cerr << prog << ": " << e.what() << "\n" << kUsage;
    return 2;
  } catch (const std::exception& e) {
    std::cerr << prog << ": " << e.what() << "\n";
    return 1;
  }
}

}  // namespace cairn::slam_cli
