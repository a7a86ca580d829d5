// Planar EKF-SLAM replay of a recording (see slam2d.hpp).
#include "cairn/mrclam/slam2d.hpp"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <fstream>
#include <memory>
#include <sstream>
#include <stdexcept>

#include <Eigen/Geometry>
#include <yaml-cpp/yaml.h>

#include "cairn/estimation/camera_projection.hpp"
#include "cairn/estimation/estimator.hpp"
#include "cairn/estimation/range_bearing_measurement.hpp"
#include "cairn/exec/executive.hpp"
#include "cairn/mrclam/mrclam.hpp"
#include "cairn/odometry/dbc.hpp"
#include "cairn/odometry/rover_samples.hpp"
#include "cairn/replay/candump_reader.hpp"
#include "cairn/replay/replay_clock.hpp"
#include "slam2d_recording.hpp"
#include "slam2d_replay.hpp"

namespace cairn::mrclam {
namespace {

namespace est = cairn::estimation;

using Detection = Slam2dDetection;
using GtLandmark = Slam2dGtLandmark;

std::vector<std::string> split_csv(const std::string& line) {
  std::vector<std::string> out;
  std::string cell;
  std::istringstream in(line);
  while (std::getline(in, cell, ',')) out.push_back(cell);
  return out;
}

double to_double(const std::string& s, const std::string& where) {
  std::size_t used = 0;
  double v = 0.0;
  try {
    v = std::stod(s, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  // The whole cell is the number (trailing blanks and a CR aside): "1.5x" is no 1.5.
  const bool parsed = used > 0;
  while (parsed && used < s.size() && (s[used] == ' ' || s[used] == '\t' || s[used] == '\r')) ++used;
  if (!parsed || used != s.size() || !std::isfinite(v)) throw std::runtime_error(where + ": expected a number, got '" + s + "'");
  return v;
}

// detections.csv: `t_ns,landmark,range_m,bearing_rad[,size_m]`, '#' lines skipped, times non-decreasing. A line
// that does not read so (a letter where a number goes, too few fields, a negative id, a time going backwards) is
// counted and left out, and the first one remembered with its file:line, as cairn-fsw treats a bad CAN line.
struct DetectionLog {
  std::vector<Detection> detections;
  std::size_t malformed = 0;
  std::string first_malformed;  // "file:line: what", empty when none
};

DetectionLog read_detections(const std::filesystem::path& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error(path.string() + ": cannot open");
  DetectionLog log;
  std::vector<Detection>& out = log.detections;
  std::string line;
  std::size_t n = 0;
  while (std::getline(in, line)) {
    ++n;
    if (line.empty() || line[0] == '#') continue;
    const std::string where = path.string() + ":" + std::to_string(n);
    try {
      const std::vector<std::string> c = split_csv(line);
      if (c.size() < 4) throw std::runtime_error("expected t_ns,landmark,range_m,bearing_rad[,size_m]");
      Detection d;
      std::size_t used = 0;
      d.t = Timestamp::from_ns(std::stoll(c[0], &used));
      if (used != c[0].size()) throw std::runtime_error("t_ns is not an integer");
      d.id = std::stoll(c[1], &used);
      if (used != c[1].size()) throw std::runtime_error("the landmark id is not an integer");
      if (d.id < 0) throw std::runtime_error("negative landmark id");
      d.range = to_double(c[2], where);
      d.bearing = to_double(c[3], where);
      d.size = c.size() > 4 ? to_double(c[4], where) : 0.0;
      if (!out.empty() && d.t < out.back().t) throw std::runtime_error("time goes backwards");
      out.push_back(d);
    } catch (const std::exception& e) {
      if (log.malformed++ == 0) {
        const std::string what = e.what();
        log.first_malformed = what.rfind(where, 0) == 0 ? what : where + ": " + what;
      }
    }
  }
  return log;
}

std::vector<GtLandmark> read_gt_landmarks(const std::filesystem::path& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error(path.string() + ": cannot open");
  std::vector<GtLandmark> out;
  std::string line;
  std::size_t n = 0;
  while (std::getline(in, line)) {
    ++n;
    if (line.empty() || line[0] == '#') continue;
    const std::vector<std::string> c = split_csv(line);
    const std::string where = path.string() + ":" + std::to_string(n);
    if (c.size() < 3) throw std::runtime_error(where + ": expected landmark,x_m,y_m[,z_m]");
    out.push_back({std::stoll(c[0]), to_double(c[1], where), to_double(c[2], where)});
  }
  return out;
}

// The ground-truth pose nearest to t within max_dt, or nullptr. No allocation.
const eval::StampedPose* nearest_pose(const eval::Trajectory& gt, Timestamp t, Duration max_dt) noexcept {
  if (gt.empty()) return nullptr;
  const auto it = std::lower_bound(gt.begin(), gt.end(), t,
                                   [](const eval::StampedPose& p, Timestamp v) { return p.t < v; });
  const eval::StampedPose* best = nullptr;
  std::int64_t best_dt = max_dt.ns + 1;
  if (it != gt.end()) {
    best = &*it;
    best_dt = std::abs((it->t - t).ns);
  }
  if (it != gt.begin()) {
    const eval::StampedPose& p = *(it - 1);
    if (std::abs((p.t - t).ns) < best_dt) {
      best = &p;
      best_dt = std::abs((p.t - t).ns);
    }
  }
  return best_dt <= max_dt.ns ? best : nullptr;
}

double yaw_of(const Eigen::Matrix3d& r) { return std::atan2(r(1, 0), r(0, 0)); }

// The CAN frames of can.log (at most options.max_frames when it is set); lines no candump parser reads are
// counted into `malformed`, the first one's file:line into `first_malformed`.
std::vector<hal::CanFrame> read_can_frames(const std::filesystem::path& recording, const Slam2dOptions& options,
                                           std::size_t& malformed, std::string& first_malformed) {
  std::vector<hal::CanFrame> frames;
  replay::CandumpReader reader;
  const std::filesystem::path log = recording / "can.log";
  if (!ok(reader.open(log.string().c_str()))) throw std::runtime_error(log.string() + ": cannot open");
  hal::CanFrame f;
  candump::IfaceName iface;
  for (;;) {
    const Status st = reader.next(f, iface, 4096);
    if (st == Status::kWouldBlock) continue;
    if (st == Status::kEmpty) break;
    if (!ok(st)) throw std::runtime_error(log.string() + ": read error");
    frames.push_back(f);
    if (options.max_frames != 0 && frames.size() >= options.max_frames) break;
  }
  malformed = static_cast<std::size_t>(reader.malformed().count);
  if (malformed > 0) first_malformed = log.string() + ":" + std::to_string(reader.malformed().reported()[0]);
  return frames;
}

Slam2dRecording load_recording(const std::filesystem::path& recording, const Slam2dOptions& options) {
  Slam2dRecording rec;
  const std::filesystem::path yaml_path = recording / "recording.yaml";
  YAML::Node root;
  try {
    root = YAML::LoadFile(yaml_path.string());
  } catch (const YAML::Exception& e) {
    throw std::runtime_error(yaml_path.string() + ": " + e.what());
  }
  // ---- configuration ----
  if (root["can"] && root["can"]["messages"]) {
    for (const auto& m : root["can"]["messages"]) rec.ackermann = rec.ackermann || m.as<std::string>() == "ACKERMANN";
  }
  if (!rec.ackermann) rec.wheels = read_wheel_parameters(recording);
  if (rec.ackermann) {
    const YAML::Node a = root["ackermann"];
    if (!a) throw std::runtime_error(yaml_path.string() + ": ACKERMANN log without an 'ackermann' section");
    rec.geometry.wheelbase_m = a["wheelbase_m"].as<double>();
    rec.geometry.encoder_offset_m = a["encoder_offset_m"].as<double>();
    rec.geometry.steering_sigma = options.calibration.odometry.steering_sigma;
  }
  const bool calibrated_ackermann = options.calibration.odometry.kind == OdometryKind::kAckermann;
  if (calibrated_ackermann != rec.ackermann) {
    throw std::runtime_error(yaml_path.string() + ": calibration.odometry.kind is " +
                             (calibrated_ackermann ? "ackermann" : "differential") + " but can.messages carry " +
                             (rec.ackermann ? "ACKERMANN" : "WHEEL_ENCODERS") + " frames");
  }
  const YAML::Node dn = root["detections"];
  if (!dn || !dn["file"]) throw std::runtime_error(yaml_path.string() + ": no 'detections' section");
  rec.sensor.planar = dn["planar"] ? dn["planar"].as<bool>() : true;
  rec.sensor.height_sigma = options.settings.landmark_height_sigma_m;
  if (const YAML::Node s = dn["sensor"]) {
    rec.sensor.eta_body_sensor.t = Eigen::Vector3d(s["x"].as<double>(), s["y"].as<double>(), s["z"].as<double>());
    const double yaw = s["yaw"].as<double>();
    rec.sensor.eta_body_sensor.q = Eigen::Vector4d(std::cos(0.5 * yaw), 0.0, 0.0, std::sin(0.5 * yaw));
  }

  std::filesystem::path dbc = options.dbc;
  if (dbc.empty() && root["can"] && root["can"]["dbc"]) dbc = root["can"]["dbc"].as<std::string>();
  if (dbc.empty() || !std::filesystem::exists(dbc)) dbc = default_dbc();
  rec.tables = std::make_unique<odometry::DbcTables>();
  odometry::DbcParseError error;
  if (!ok(odometry::load_dbc(dbc.string().c_str(), *rec.tables, error))) {
    throw std::runtime_error(dbc.string() + ":" + std::to_string(error.line) + ": " + error.message.data());
  }
  rec.decoder = std::make_unique<odometry::RoverFrameDecoder>();
  if (!ok(rec.decoder->init(*rec.tables))) throw std::runtime_error(dbc.string() + ": rover decoder rejects the DBC");

  // ---- inputs, all read before the replay loop ----
  rec.frames = read_can_frames(recording, options, rec.can_malformed, rec.first_malformed_can_line);
  if (rec.frames.empty()) throw std::runtime_error("no CAN frames");
  DetectionLog detections = read_detections(recording / dn["file"].as<std::string>());
  rec.dets = std::move(detections.detections);
  rec.detections_malformed = detections.malformed;
  rec.first_malformed_detection = std::move(detections.first_malformed);
  // The sensor's range model (calibration.range_sensor), undone once before the loop: r_meas = offset + scale·r,
  // or for a depth (MRCLAM's barcode ranges, from the barcode's apparent size) offset + scale·r·cos b.
  const RangeSensorCalibration& rs = options.calibration.range_sensor;
  for (Detection& d : rec.dets) {
    const double c = rs.model == RangeModel::kDepth ? std::cos(d.bearing) : 1.0;
    if (c > 0.1) d.range = (d.range - rs.offset_m) / (rs.scale * c);
  }
  if (std::filesystem::exists(recording / "groundtruth.tum")) {
    const eval::LoadResult g = eval::read_tum((recording / "groundtruth.tum").string());
    if (!g.ok()) throw std::runtime_error(g.error);
    rec.gt = g.trajectory;
  }
  rec.gt_has_heading = !(root["groundtruth"] && root["groundtruth"]["pose_of"] &&
                         root["groundtruth"]["pose_of"].as<std::string>() == "gps");
  if (dn["landmarks_groundtruth"] && std::filesystem::exists(recording / dn["landmarks_groundtruth"].as<std::string>())) {
    rec.gt_landmarks = read_gt_landmarks(recording / dn["landmarks_groundtruth"].as<std::string>());
  }
  if (root["initial_pose"]) {
    rec.start = Eigen::Vector3d(root["initial_pose"]["x"].as<double>(), root["initial_pose"]["y"].as<double>(),
                                root["initial_pose"]["yaw"].as<double>());
  } else if (rec.gt_has_heading && !rec.gt.empty()) {
    // The start pose is known (as in the dead-reckoning baseline): the ground truth nearest the first frame.
    const eval::StampedPose* p = nearest_pose(rec.gt, rec.frames.front().time, Duration::milliseconds(200));
    if (p == nullptr) throw std::runtime_error("no ground truth near the first frame");
    rec.start = Eigen::Vector3d(p->position.x(), p->position.y(), yaw_of(p->rotation));
  }
  return rec;
}

// The filter after the run, for the score (the estimator's camera rig points at `projection`, unused here).
struct Slam2dRun {
  est::PinholeProjection projection;
  std::unique_ptr<est::Estimator> estimator;
};

// The replay of a loaded recording through the planar EKF-SLAM on fsw/exec's executive into `run`; fills the
// run's counts, the estimated trajectory and the timing of r.
void run_filter(Slam2dRecording& rec, const Slam2dOptions& options, Slam2dRun& run, Slam2dResult& r) {
  const bool ackermann = rec.ackermann;
  const est::RangeBearingSensor& sensor = rec.sensor;
  const RangeBearingSettings& settings = options.settings;
  const RangeSensorCalibration& range_sensor = options.calibration.range_sensor;
  const OdometryCalibration& odometry = options.calibration.odometry;
  const std::vector<Detection>& dets = rec.dets;
  const Eigen::Vector3d& start = rec.start;

  // ---- estimator ----
  est::CameraRig rig;  // the estimator's camera rig is unused here
  rig.projection = &run.projection;
  run.estimator = std::make_unique<est::Estimator>();
  est::Estimator* const estimator = run.estimator.get();
  est::EstimatorConfig config;
  config.capacity = settings.state_capacity;
  const bool yaw_bias = settings.estimate_turn_bias && !ackermann;
  config.robot_dim = est::robot::kPoseDim + (yaw_bias ? 1 : 0);
  config.x0.fill(0.0);
  config.x0[0] = start.x();
  config.x0[1] = start.y();
  config.x0[3] = std::cos(0.5 * start.z());
  config.x0[6] = std::sin(0.5 * start.z());
  config.p0_diag.fill(0.0);
  const double sa = settings.initial_attitude_sigma, sp = settings.initial_position_sigma_m;
  for (int k = 0; k < est::robot::kPoseDim; ++k) config.p0_diag[static_cast<std::size_t>(k)] = sa * sa;
  config.p0_diag[0] = config.p0_diag[1] = sp * sp;
  if (yaw_bias) {
    config.x0[est::kYawPerMetre] = odometry.turn_bias_mean;
    config.p0_diag[est::kYawPerMetre] = odometry.turn_bias_sigma * odometry.turn_bias_sigma;
  }
  const double gate2 = settings.gate_chi2(2);
  config.update.chi2_gate[2] = gate2;
  config.update.chi2_gate[3] = settings.gate_chi2(3);
  config.delete_after_misses = 0xFFFFFFFFu;  // map management is this runner's (probation), not end_frame's
  if (!ok(estimator->init(config, rig))) throw std::runtime_error("estimator rejects its configuration");
  // ---- work space, sized before the loop (the replay sizes the outputs) ----
  std::int64_t max_known_id = 0;
  for (const Detection& d : dets) max_known_id = std::max(max_known_id, d.id);
  if (max_known_id > 1'000'000) throw std::runtime_error("landmark ids above 10^6 in detections.csv");
  std::vector<est::LandmarkId> known(static_cast<std::size_t>(max_known_id + 1), est::kInvalidLandmarkId);
  constexpr int kMaxScan = 64;  // detections used per scan (bounded work)
  auto blocks = std::make_unique<std::array<est::MeasurementBlock, kMaxScan>>();
  est::MeasurementBlock probe;
  struct Candidate {
    int det = -1;
    est::LandmarkId id = est::kInvalidLandmarkId;
    double d2 = 0.0;
  };
  std::array<Candidate, kMaxScan> cand{};
  std::array<int, kMaxScan> to_create{};

  const double huber_chi2 = settings.huber_k * settings.huber_k;
  const double reject_chi2 = settings.reject_chi2();
  const double new_landmark_chi2 = settings.new_landmark_chi2();
  auto noise_for = [&](double range) { return slam2d_detection_noise(range_sensor, range); };

  // The block of one sighting of landmark `lid`, robustly weighted (Huber-like): beyond the Mahalanobis distance
  // huber_k its R is scaled by NIS / huber_k² (its NIS drops to about huber_k², its pull is bounded), beyond the
  // reject quantile it is dropped; the update's χ² gate then sees only what is left. False when no block was added.
  auto add_block = [&](est::LandmarkId lid, const est::RangeBearing& z, const Eigen::Matrix3d& rr, int& nb) {
    const est::LandmarkEntry* e = estimator->landmark(lid);
    est::MeasurementBlock& b = (*blocks)[static_cast<std::size_t>(nb)];
    if (e == nullptr || !ok(est::make_range_bearing_block(estimator->state(), *e, sensor, z, rr, b))) return false;
    Eigen::Matrix3d s3;
    est::block_innovation(estimator->state(), b, s3);
    const Eigen::Vector2d y = b.residual.head<2>();
    const double nis = y.dot(s3.topLeftCorner<2, 2>().inverse() * y);
    if (nis > reject_chi2) {
      ++r.gated;
      return false;
    }
    if (nis > huber_chi2) b.r.topLeftCorner<2, 2>() *= nis / huber_chi2 * 1.0001;
    ++nb;
    return true;
  };

  // One scan (all detections sharing a time stamp): association, one batched update, then new landmarks. A
  // detection with an id is associated by it; one without by gated nearest neighbour.
  auto update_scan = [&](std::size_t first, std::size_t last) {
    int nb = 0, nc = 0, ncreate = 0;
    for (std::size_t k = first; k < last && (k - first) < static_cast<std::size_t>(kMaxScan); ++k) {
      const Detection& d = dets[k];
      if (!slam2d_in_range(range_sensor, d)) continue;
      ++r.detections_used;
      est::RangeBearing z;
      z.range = d.range;
      z.bearing = d.bearing;
      const Eigen::Matrix3d rr = noise_for(d.range);
      if (d.id != 0) {
        const est::LandmarkId lid = known[static_cast<std::size_t>(d.id)];
        if (lid == est::kInvalidLandmarkId) {
          // The first sighting initialises; a second one of the same landmark in this scan waits.
          bool pending = false;
          for (int c = 0; c < ncreate; ++c) pending = pending || dets[first + static_cast<std::size_t>(to_create[static_cast<std::size_t>(c)])].id == d.id;
          if (!pending) to_create[static_cast<std::size_t>(ncreate++)] = static_cast<int>(k - first);
          continue;
        }
        (void)add_block(lid, z, rr, nb);
        continue;
      }
      // Gated nearest neighbour over the map (Mahalanobis distance of the innovation).
      double best = 1e300;
      est::LandmarkId best_id = est::kInvalidLandmarkId;
      const PointQuaternion pose = estimator->robot_pose();
      const Eigen::Vector2d sensor_xy = pose.transop(sensor.eta_body_sensor.t).head<2>();
      for (const est::LandmarkEntry& e : estimator->landmarks().entries()) {
        const Eigen::Vector3d l = estimator->state().segment<3>(e.offset);
        // A cheap pre-gate on the range from the sensor before the Mahalanobis test.
        const double dist = (l.head<2>() - sensor_xy).norm();
        if (std::abs(dist - d.range) > 2.0 + d.range * 0.2) continue;
        if (!ok(est::make_range_bearing_block(estimator->state(), e, sensor, z, rr, probe))) continue;
        Eigen::Matrix3d s;
        est::block_innovation(estimator->state(), probe, s);
        const Eigen::Matrix2d s2 = s.topLeftCorner<2, 2>();
        const Eigen::Vector2d y = probe.residual.head<2>();
        const double d2 = y.dot(s2.inverse() * y);
        if (d2 < best) {
          best = d2;
          best_id = e.id;
        }
      }
      if (best <= gate2) {
        cand[static_cast<std::size_t>(nc++)] = Candidate{static_cast<int>(k - first), best_id, best};
      } else if (best > new_landmark_chi2) {
        to_create[static_cast<std::size_t>(ncreate++)] = static_cast<int>(k - first);
      } else {
        ++r.ambiguous;
      }
    }
    // Nearest neighbour: one detection per landmark per scan; the closest keeps it, the others are ambiguous.
    for (int a = 0; a < nc; ++a) {
      const Candidate& ca = cand[static_cast<std::size_t>(a)];
      bool keep = true;
      for (int b = 0; b < nc; ++b) {
        const Candidate& cb = cand[static_cast<std::size_t>(b)];
        if (a != b && cb.id == ca.id && (cb.d2 < ca.d2 || (cb.d2 == ca.d2 && b < a))) keep = false;
      }
      if (!keep) {
        ++r.ambiguous;
        continue;
      }
      const Detection& d = dets[first + static_cast<std::size_t>(ca.det)];
      est::RangeBearing z;
      z.range = d.range;
      z.bearing = d.bearing;
      (void)add_block(ca.id, z, noise_for(d.range), nb);
    }
    est::UpdateResult ur;
    if (ok(estimator->update({}, std::span<const est::MeasurementBlock>(blocks->data(), static_cast<std::size_t>(nb)),
                             &ur))) {
      r.accepted += static_cast<std::size_t>(ur.accepted);
      r.gated += static_cast<std::size_t>(ur.gated);
    } else {
      ++r.update_failures;
    }
    for (int c = 0; c < ncreate; ++c) {
      const Detection& d = dets[first + static_cast<std::size_t>(to_create[static_cast<std::size_t>(c)])];
      est::RangeBearing z;
      z.range = d.range;
      z.bearing = d.bearing;
      est::Descriptor desc;
      desc.feature_id = static_cast<std::uint32_t>(d.id);
      const Result<est::LandmarkId> id = est::add_range_bearing_landmark(*estimator, sensor, z, noise_for(d.range), desc);
      if (!id.ok()) continue;
      ++r.created;
      if (d.id != 0) known[static_cast<std::size_t>(d.id)] = id.value();
    }
    if (settings.probation_scans > 0) {
      // Probation of the landmarks started from detections without an id (feature_id 0): clutter goes.
      const std::uint32_t frame = estimator->frame();
      for (int i = estimator->landmarks().size() - 1; i >= 0; --i) {
        const est::LandmarkEntry& e = estimator->landmarks().at(i);
        if (e.descriptor.feature_id == 0 &&
            frame - e.created_frame >= static_cast<std::uint32_t>(settings.probation_scans) &&
            e.hits < static_cast<std::uint32_t>(settings.probation_min_hits)) {
          if (ok(estimator->remove_landmark(e.id))) ++r.removed;
        }
      }
    }
  };

  // ---- the replay: fsw/exec's executive on the recording's logical time (slam2d_replay.hpp, the schedule of
  // docs/real-data.md), with the EKF behind the replay's filter interface ----
  struct EkfFilter {
    est::Estimator& estimator;
    bool yaw_bias;
    decltype(update_scan)& scan;
    const Detection* dets;
    [[nodiscard]] Status predict(const est::MotionModel& m, const est::MotionInput& u, double dt) noexcept {
      return estimator.predict(m, u, dt);
    }
    void process_scan(std::span<const Detection> d, Slam2dResult&) noexcept {
      const std::size_t first = static_cast<std::size_t>(d.data() - dets);
      scan(first, first + d.size());
    }
    [[nodiscard]] Eigen::Vector3d pose() const noexcept {
      const PointQuaternion p = estimator.robot_pose();
      return {p.t.x(), p.t.y(), est::quat_yaw(p.q)};
    }
    [[nodiscard]] bool pose_covariance(Eigen::Matrix3d& sig) const noexcept {
      const PointQuaternion p = estimator.robot_pose();
      Eigen::Matrix<double, 3, 7> j = Eigen::Matrix<double, 3, 7>::Zero();
      j(0, 0) = 1.0;
      j(1, 1) = 1.0;
      j.block<1, 4>(2, 3) = est::d_quat_yaw(p.q);
      const Eigen::Matrix<double, 7, 7> pp = estimator.state().cov_block<7, 7>(0, 0);  // the pose block
      sig = j * pp * j.transpose();
      return true;
    }
    [[nodiscard]] int landmark_count() const noexcept { return estimator.landmarks().size(); }
    [[nodiscard]] bool turn_bias() const noexcept { return yaw_bias; }
  };
  EkfFilter filter{*estimator, yaw_bias, update_scan, dets.data()};
  replay_slam2d(rec, options, filter, r);
}

// The score of a run: the map from the estimator, then score_slam2d against the ground truth.
void score_run(const Slam2dRecording& rec, const Slam2dRun& run, const Slam2dOptions& options, Slam2dResult& r) {
  const est::Estimator& estimator = *run.estimator;
  // ---- results ----
  r.faults = estimator.health().faults;
  r.landmarks = estimator.landmarks().size();
  for (const est::LandmarkEntry& e : estimator.landmarks().entries()) {
    MapPoint m;
    m.identified = e.descriptor.feature_id != 0;
    m.source_id = m.identified ? static_cast<std::int64_t>(e.descriptor.feature_id) : static_cast<std::int64_t>(e.id);
    m.x = estimator.state().mean()(e.offset);
    m.y = estimator.state().mean()(e.offset + 1);
    m.var_x = estimator.state().cov(e.offset, e.offset);
    m.var_y = estimator.state().cov(e.offset + 1, e.offset + 1);
    r.map.push_back(m);
  }
  score_slam2d(rec, options, r);
}

}  // namespace

Slam2dRecording load_slam2d_recording(const std::filesystem::path& recording, const Slam2dOptions& options) {
  return load_recording(recording, options);
}

const eval::StampedPose* nearest_ground_truth(const eval::Trajectory& gt, Timestamp t, Duration max_dt) noexcept {
  return nearest_pose(gt, t, max_dt);
}

void score_slam2d(const Slam2dRecording& rec, const Slam2dOptions& options, Slam2dResult& r) {
  const eval::Trajectory& gt = rec.gt;
  const std::vector<GtLandmark>& gt_landmarks = rec.gt_landmarks;
  if (!gt.empty()) {
    eval::EvalOptions eo;
    eo.max_dt = options.max_dt;
    eo.align = eval::AlignMode::kSe3;
    r.aligned = eval::evaluate(gt, r.estimate, eo);
    eo.align = eval::AlignMode::kNone;
    r.unaligned = eval::evaluate(gt, r.estimate, eo);
    if (r.aligned.ok() && !gt_landmarks.empty()) {
      double sum = 0.0;
      for (const MapPoint& m : r.map) {
        for (const GtLandmark& g : gt_landmarks) {
          if (!m.identified || g.id != m.source_id) continue;
          const Eigen::Vector3d p = r.aligned.alignment.apply(Eigen::Vector3d(m.x, m.y, 0.0));
          sum += (p.head<2>() - Eigen::Vector2d(g.x, g.y)).squaredNorm();
          ++r.landmarks_compared;
        }
      }
      if (r.landmarks_compared > 0) r.landmark_rms_m = std::sqrt(sum / static_cast<double>(r.landmarks_compared));
    }
  }
}


Slam2dOptions load_slam_options(const std::filesystem::path& recording, const std::filesystem::path& config) {
  Slam2dOptions o;
  o.settings = read_range_bearing_settings(config.empty() ? default_range_bearing_config() : config);
  o.calibration = read_recording_calibration(recording);
  return o;
}

bool set_slam_option(Slam2dOptions& o, const std::string& kv) {
  const std::size_t eq = kv.find('=');
  if (eq == std::string::npos) return false;
  const std::string k = kv.substr(0, eq);
  const std::string text = kv.substr(eq + 1);
  double v = 0.0;
  std::size_t used = 0;
  try {
    v = std::stod(text, &used);
  } catch (const std::exception&) {
    return false;
  }
  if (used != text.size() || !std::isfinite(v)) return false;
  RangeBearingSettings& s = o.settings;
  RangeSensorCalibration& r = o.calibration.range_sensor;
  OdometryCalibration& d = o.calibration.odometry;
  auto probability = [&](double& out) {
    if (!(v > 0.0 && v < 1.0)) return false;
    out = v;
    return true;
  };
  // Settings (config/range-bearing.yaml).
  if (k == "gate_probability") return probability(s.gate_probability);
  if (k == "new_landmark_probability") return probability(s.new_landmark_probability);
  if (k == "reject_probability") return probability(s.reject_probability);
  if (k == "huber_k") s.huber_k = v;
  else if (k == "probation_scans") s.probation_scans = static_cast<int>(v);
  else if (k == "probation_min_hits") s.probation_min_hits = static_cast<int>(v);
  else if (k == "state_capacity") s.state_capacity = static_cast<int>(v);
  else if (k == "initial_position_sigma_m") s.initial_position_sigma_m = v;
  else if (k == "initial_attitude_sigma") s.initial_attitude_sigma = v;
  else if (k == "height_sigma_m") s.landmark_height_sigma_m = v;
  else if (k == "planar_hold_sigma") s.planar_hold_sigma = v;
  else if (k == "estimate_turn_bias") s.estimate_turn_bias = v != 0.0;
  else if (k.starts_with("fastslam_") || k.starts_with("rbpf_")) {
    // The particle filters' sections: fastslam_* (FastSLAM 2.0) and rbpf_* (seed 004's RBPF).
    FastSlamSettings& pf = k.starts_with("rbpf_") ? s.rbpf : s.fastslam;
    const std::string key = k.substr(k.find('_') + 1);
    if (key == "particles") {
      if (!(v >= 1.0 && v <= 1e6 && v == std::floor(v))) return false;
      pf.particles = static_cast<int>(v);
    } else if (key == "seed") {
      if (!(v >= 0.0 && v <= 9e15 && v == std::floor(v))) return false;
      pf.seed = static_cast<std::uint64_t>(v);
    } else if (key == "resample_threshold") {
      if (!(v >= 0.0)) return false;
      pf.resample_threshold = v;
    } else if (key == "estimate_turn_bias") {
      pf.estimate_turn_bias = v != 0.0;
    } else {
      return false;
    }
  }
  // Calibration of the range sensor (recording.yaml calibration.range_sensor).
  else if (k == "range_is_depth") r.model = v != 0.0 ? RangeModel::kDepth : RangeModel::kEuclidean;
  else if (k == "range_offset_m") r.offset_m = v;
  else if (k == "range_scale") r.scale = v;
  else if (k == "range_sigma_m") r.sigma_m = v;
  else if (k == "range_sigma_per_m") r.sigma_per_m = v;
  else if (k == "bearing_sigma_rad") r.bearing_sigma_rad = v;
  else if (k == "min_range_m") r.min_range_m = v;
  else if (k == "max_range_m") r.max_range_m = v;
  // Calibration of the odometry (calibration.odometry).
  else if (k == "yaw_rate_scale") d.yaw_rate_scale = v;
  else if (k == "speed_scale") d.speed_scale = v;
  else if (k == "speed_sigma_mps") d.noise.speed_sigma = v;
  else if (k == "speed_sigma_per_mps") d.noise.speed_sigma_per_mps = v;
  else if (k == "yaw_rate_sigma_radps") d.noise.yaw_rate_sigma = v;
  else if (k == "yaw_rate_sigma_per_radps") d.noise.yaw_rate_sigma_per_radps = v;
  else if (k == "yaw_rate_sigma_per_mps") d.noise.yaw_rate_sigma_per_mps = v;
  else if (k == "lateral_sigma_mps") d.noise.lateral_sigma = v;
  else if (k == "turn_bias_mean_rad_per_m") d.turn_bias_mean = v;
  else if (k == "turn_bias_sigma_rad_per_m") d.turn_bias_sigma = v;
  else if (k == "turn_bias_random_walk") d.noise.yaw_per_metre_random_walk = v;
  else if (k == "steering_sigma_rad") d.steering_sigma = v;
  else return false;
  return true;
}

Slam2dResult run_slam2d(const std::filesystem::path& recording, const Slam2dOptions& options) {
  Slam2dRecording rec = load_recording(recording, options);
  Slam2dResult r;
  r.detections_malformed = rec.detections_malformed;
  r.first_malformed_detection = rec.first_malformed_detection;
  r.can_malformed = rec.can_malformed;
  r.first_malformed_can_line = rec.first_malformed_can_line;
  Slam2dRun run;
  run_filter(rec, options, run, r);
  score_run(rec, run, options, r);
  return r;
}

}  // namespace cairn::mrclam
