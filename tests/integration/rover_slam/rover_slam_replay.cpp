// Test-side harness of RoverSlam on a cairn recording (e.g. `cairn-sim rover` → build/sim/default): reads
// can.log through the rover frame decoder and the OdometryTracker, camera0/ through read_pgm and the
// FeatureExtractor, runs RoverSlam as fast as possible and writes the body poses at the frame times as TUM.
// It runs the pipeline through fsw/slam's FusionLoop, as cairn-fsw's estimate task does, without the executive.
//   rover_slam_replay --recording DIR --out FILE.tum [--dead-reckoning] [--frames N] [--no-rigid] [--no-ransac]
// Host tool: allocates and throws freely.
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
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "cairn/eval/trajectory.hpp"
#include "cairn/integrity/integrity_monitor.hpp"
#include "cairn/odometry/dbc.hpp"
#include "cairn/odometry/odometry_tracker.hpp"
#include "cairn/odometry/rover_samples.hpp"
#include "cairn/replay/candump_reader.hpp"
#include "cairn/replay/pgm.hpp"
#include "cairn/slam/fusion_loop.hpp"
#include "cairn/slam/rover_slam.hpp"
#include "cairn/vision/feature_extractor.hpp"
#include "cairn/vision/lens_models.hpp"

namespace fs = std::filesystem;
using namespace cairn;

namespace {

struct Args {
  fs::path recording;
  fs::path out;
  bool dead_reckoning = false;
  bool rigid = true;
  bool ransac = true;
  long frames = -1;
  bool quiet = false;
};

vision::LensParams read_lens(const YAML::Node& cam) {
  vision::LensParams p;
  const YAML::Node lens = cam["lens"];
  const auto size = cam["image_size"];
  p.width = size[0].as<int>();
  p.height = size[1].as<int>();
  const auto k = lens["intrinsics"];
  p.fx = k[0].as<double>();
  p.fy = k[1].as<double>();
  p.cx = k[2].as<double>();
  p.cy = k[3].as<double>();
  const std::string model = lens["distortion_model"] ? lens["distortion_model"].as<std::string>() : "none";
  p.kind = model == "equidistant" ? vision::LensKind::kKannalaBrandt : vision::LensKind::kPinholeRadTan;
  if (lens["distortion"]) {
    for (std::size_t i = 0; i < lens["distortion"].size() && i < 5; ++i) p.distortion[i] = lens["distortion"][i].as<double>();
  }
  return p;
}

PointQuaternion read_extrinsic(const YAML::Node& cam) {
  const auto t = cam["T_body_camera"];
  Eigen::Matrix3d r;
  Eigen::Vector3d p;
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) r(i, j) = t[static_cast<std::size_t>(4 * i + j)].as<double>();
    p[i] = t[static_cast<std::size_t>(4 * i + 3)].as<double>();
  }
  PointQuaternion e;
  e.t = p;
  e.q = from_eigen_quaternion(Eigen::Quaterniond(r).normalized());
  return e;
}

struct FrameEntry {
  Timestamp t;
  std::string file;
};

std::vector<FrameEntry> read_frames_csv(const fs::path& dir) {
  std::ifstream in(dir / "camera0" / "frames.csv");
  if (!in) throw std::runtime_error("no camera0/frames.csv in " + dir.string());
  std::vector<FrameEntry> out;
  std::string line;
  bool header = true;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    if (header) {
      header = false;
      continue;
    }
    const auto c = line.find(',');
    if (c == std::string::npos) continue;
    out.push_back({Timestamp::from_ns(std::stoll(line.substr(0, c))), line.substr(c + 1)});
  }
  return out;
}

struct CanSample {
  Timestamp t;
  odometry::RoverSample s;
};

}  // namespace

int main(int argc, char** argv) try {
  Args a;
  for (int i = 1; i < argc; ++i) {
    const std::string k = argv[i];
    auto next = [&]() -> std::string {
      if (i + 1 >= argc) throw std::runtime_error(k + " needs a value");
      return argv[++i];
    };
    if (k == "--recording") a.recording = next();
    else if (k == "--out") a.out = next();
    else if (k == "--dead-reckoning") a.dead_reckoning = true;
    else if (k == "--no-rigid") a.rigid = false;
    else if (k == "--no-ransac") a.ransac = false;
    else if (k == "--frames") a.frames = std::stol(next());
    else if (k == "--quiet") a.quiet = true;
    else throw std::runtime_error("unknown argument " + k);
  }
  if (a.recording.empty() || a.out.empty()) throw std::runtime_error("usage: --recording DIR --out FILE.tum");

  const YAML::Node rec = YAML::LoadFile((a.recording / "recording.yaml").string());
  const YAML::Node cam = rec["cameras"]["camera0"];
  const vision::LensParams lens_params = read_lens(cam);
  vision::LensStorage lens;
  if (!ok(vision::make_lens(lens_params, lens))) throw std::runtime_error("bad lens in recording.yaml");
  const PointQuaternion extrinsic = read_extrinsic(cam);

  // CAN: decode every frame up front (a host tool; the flight path decodes frame by frame).
  fs::path dbc = fs::path(CAIRN_SOURCE_DIR) / "config" / "rover.dbc";
  auto tables = std::make_unique<odometry::DbcTables>();
  odometry::DbcParseError dbc_error;
  if (!ok(odometry::load_dbc(dbc.string().c_str(), *tables, dbc_error))) throw std::runtime_error("cannot load " + dbc.string());
  auto decoder = std::make_unique<odometry::RoverFrameDecoder>();
  if (!ok(decoder->init(*tables))) throw std::runtime_error("decoder rejects the DBC");
  replay::CandumpReader reader;
  if (!ok(reader.open((a.recording / "can.log").string().c_str()))) throw std::runtime_error("cannot open can.log");
  std::vector<CanSample> can;
  for (;;) {
    hal::CanFrame frame;
    candump::IfaceName iface;
    const Status st = reader.next(frame, iface, 4096);
    if (st == Status::kWouldBlock) continue;
    if (st == Status::kEmpty) break;
    if (!ok(st)) throw std::runtime_error("can.log read error");
    odometry::RoverSample s;
    if (!ok(decoder->decode(frame, s))) continue;
    if (s.kind == odometry::SampleKind::kWheel) can.push_back({s.wheel.time, s});
    if (s.kind == odometry::SampleKind::kGyro) can.push_back({s.gyro.time, s});
  }
  std::stable_sort(can.begin(), can.end(), [](const CanSample& x, const CanSample& y) { return x.t < y.t; });

  std::vector<FrameEntry> frames = read_frames_csv(a.recording);
  if (a.frames >= 0 && static_cast<std::size_t>(a.frames) < frames.size()) frames.resize(static_cast<std::size_t>(a.frames));

  // Start pose: the ground truth's first pose (the map frame is the rover's start; se3 alignment follows anyway).
  slam::RoverSlamConfig cfg;
  cfg.estimator.capacity = 1200;
  cfg.estimator.rho0 = 0.1;
  cfg.estimator.sigma_rho = 0.5;
  cfg.estimator.x0.fill(0.0);
  cfg.estimator.x0[3] = 1.0;
  const eval::LoadResult gt = eval::read_tum((a.recording / "groundtruth.tum").string());
  if (gt.ok() && !gt.trajectory.empty()) {
    const Eigen::Quaterniond q(gt.trajectory.front().rotation);
    for (int i = 0; i < 3; ++i) cfg.estimator.x0[static_cast<std::size_t>(i)] = gt.trajectory.front().position[i];
    cfg.estimator.x0[3] = q.w();
    cfg.estimator.x0[4] = q.x();
    cfg.estimator.x0[5] = q.y();
    cfg.estimator.x0[6] = q.z();
  }
  cfg.estimator.p0_diag.fill(0.0);
  for (int i = 0; i < 7; ++i) cfg.estimator.p0_diag[static_cast<std::size_t>(i)] = 1e-6;
  for (int i = 7; i < 13; ++i) cfg.estimator.p0_diag[static_cast<std::size_t>(i)] = 1e-2;
  for (int i = 13; i < 16; ++i) cfg.estimator.p0_diag[static_cast<std::size_t>(i)] = 2.5e-5;
  if (const char* e = std::getenv("CAIRN_SLAM_SPEED_SIGMA")) cfg.noise.speed_sigma = std::atof(e);
  if (const char* e = std::getenv("CAIRN_SLAM_MAX_DIM")) cfg.max_state_dim = std::atoi(e);
  if (const char* e = std::getenv("CAIRN_SLAM_TARGET")) cfg.target_in_view = std::atoi(e);
  if (const char* e = std::getenv("CAIRN_SLAM_RB_TH")) cfg.rigid_body.generation.threshold = std::atof(e);
  if (const char* e = std::getenv("CAIRN_SLAM_RB_WINDOW")) cfg.rigid_body.generation.window = std::atoi(e);
  if (const char* e = std::getenv("CAIRN_SLAM_RB_RADIUS")) cfg.cluster_radius_m = std::atof(e);
  if (const char* e = std::getenv("CAIRN_SLAM_MAX_POINTS")) cfg.max_point_updates = std::atoi(e);
  if (const char* e = std::getenv("CAIRN_SLAM_MIN_DIST")) cfg.min_new_distance_px = std::atof(e);
  if (const char* e = std::getenv("CAIRN_SLAM_PER_CELL")) cfg.new_per_cell = std::atoi(e);
  if (const char* e = std::getenv("CAIRN_SLAM_MAX_NEW")) cfg.max_new_per_frame = std::atoi(e);
  if (const char* e = std::getenv("CAIRN_SLAM_RHO0")) cfg.estimator.rho0 = std::atof(e);
  if (const char* e = std::getenv("CAIRN_SLAM_SIGMA_RHO")) cfg.estimator.sigma_rho = std::atof(e);
  if (const char* e = std::getenv("CAIRN_SLAM_PIXEL_SIGMA")) cfg.pixel_sigma = std::atof(e);
  cfg.vision_enabled = !a.dead_reckoning;
  cfg.rigid_bodies = a.rigid;
  cfg.ransac = a.ransac;
  auto slam = std::make_unique<slam::RoverSlam>();
  if (const Status s = slam->init(cfg, *lens.get(), extrinsic); !ok(s)) throw std::runtime_error(std::string("RoverSlam init: ") + to_string(s));

  odometry::OdometryTracker tracker;
  const odometry::OdometryTrackerConfig tracker_config{};
  if (!ok(tracker.init(tracker_config))) throw std::runtime_error("tracker init");
  integrity::IntegrityMonitor monitor;
  if (!monitor.configure(integrity::IntegrityConfig{}, slam->config().noise)) throw std::runtime_error("monitor init");
  slam::FusionLoop fusion(*slam, tracker, monitor);
  vision::ExtractorConfig xcfg;
  xcfg.max_width = lens_params.width;
  xcfg.max_height = lens_params.height;
  xcfg.grid_cols = 16;
  xcfg.grid_rows = 12;
  xcfg.cell_cap = 8;
  xcfg.max_features = 400;
  auto extractor = std::make_unique<vision::FeatureExtractor>();
  if (!ok(extractor->init(xcfg))) throw std::runtime_error("extractor init");
  auto features = std::make_unique<vision::FeatureFrame>();
  std::vector<std::uint8_t> pixels(static_cast<std::size_t>(lens_params.width * lens_params.height));
  std::vector<std::uint8_t> scratch(pixels.size() * 2);

  // Rocks of the simulation (rocks.csv, when present): how many rigid bodies sit on a rock.
  struct Rock {
    Eigen::Vector3d c;
    double r;
    Eigen::Vector3d radii;
    Eigen::Matrix3d R;  // R_world_rock
  };
  std::vector<Rock> rocks;
  {
    std::ifstream in(a.recording / "rocks.csv");
    std::string line;
    std::getline(in, line);
    while (std::getline(in, line)) {
      std::stringstream ss(line);
      std::string tok;
      std::vector<double> v;
      while (std::getline(ss, tok, ',')) v.push_back(std::stod(tok));
      if (v.size() >= 11) {
        rocks.push_back({Eigen::Vector3d(v[1], v[2], v[3]), std::max({v[4], v[5], v[6]}), Eigen::Vector3d(v[4], v[5], v[6]),
                         Eigen::Quaterniond(v[7], v[8], v[9], v[10]).normalized().toRotationMatrix()});
      }
    }
  }
  // The estimate drifts: map points are compared with the rocks after moving them with the current pose error
  // (world ← body by the truth, body ← map by the estimate).
  std::size_t gi = 0;
  const auto map_to_world = [&](Timestamp t, const PointQuaternion& est) {
    while (gi + 1 < gt.trajectory.size() && gt.trajectory[gi + 1].t <= t) ++gi;
    PointQuaternion truth;
    truth.t = gt.trajectory.empty() ? Eigen::Vector3d::Zero() : gt.trajectory[gi].position;
    truth.q = gt.trajectory.empty() ? quat_identity()
                                    : from_eigen_quaternion(Eigen::Quaterniond(gt.trajectory[gi].rotation));
    return compose(truth, est.inverse());
  };
  std::uint64_t rb_seen = 0, rb_on_rock = 0;
  double rb_body_points = 0.0;

  // CAIRN_SLAM_ROCK_TRACE=1: which features and landmarks lie on a rock, by casting their rays (true camera pose
  // for features; the landmark's first-sighting ray moved by the pose error for landmarks) against the rocks'
  // ellipsoids. Ground occlusion in front of a rock is ignored (the yard is nearly flat).
  const bool trace = std::getenv("CAIRN_SLAM_ROCK_TRACE") != nullptr && !rocks.empty();
  const auto rock_hit = [&](const Eigen::Vector3d& o, const Eigen::Vector3d& d) {
    int best = -1;
    double best_t = 1e9;
    for (std::size_t k = 0; k < rocks.size(); ++k) {
      const Rock& r = rocks[k];
      const Eigen::Vector3d oc = o - r.c;
      const double along = oc.dot(d);
      if ((oc - along * d).squaredNorm() > r.r * r.r || along > 0.0) continue;  // misses the bounding sphere
      const Eigen::Vector3d ol = (r.R.transpose() * oc).cwiseQuotient(r.radii);
      const Eigen::Vector3d dl = (r.R.transpose() * d).cwiseQuotient(r.radii);
      const double a = dl.squaredNorm(), b = ol.dot(dl), c = ol.squaredNorm() - 1.0;
      const double disc = b * b - a * c;
      if (disc < 0.0) continue;
      const double t = (-b - std::sqrt(disc)) / a;
      if (t > 0.0 && t < best_t) {
        best_t = t;
        best = static_cast<int>(k);
      }
    }
    return best;
  };
  struct Trace {
    int rock = -1;
    std::uint32_t created_frame = 0;
    bool xyz = false;
    bool candidate = false;  // stays true while it lives: hits only grow, a map point's variance only shrinks
  };
  std::vector<Trace> traced(1 << 20);  // by landmark id (ids ascend from 1)
  std::uint64_t tr_features = 0, tr_features_rock = 0, tr_created = 0, tr_created_rock = 0, tr_xyz = 0,
                tr_xyz_rock = 0, tr_cand = 0, tr_cand_rock = 0, tr_frames = 0;
  std::uint64_t tr_frames_rock_ge[7] = {0, 0, 0, 0, 0, 0, 0};  // frames where some rock holds >= k candidates
  std::vector<int> per_rock(rocks.size(), 0), per_rock_all(rocks.size(), 0);
  std::vector<float> resp_rock, resp_ground;
  std::vector<int> feat_per_rock(rocks.size(), 0);
  std::uint64_t fpr_n = 0, fpr_sum = 0, fpr_ge6 = 0;
  int fpr_max = 0;
  std::vector<double> rock_vi;
  double tr_rock_span_sum = 0.0;
  std::uint64_t tr_rock_span_n = 0;

  eval::Trajectory out;
  std::size_t ci = 0;
  double extract_ms = 0.0, slam_ms = 0.0, max_slam_ms = 0.0;
  const auto push_until = [&](Timestamp t) {
    while (ci < can.size() && can[ci].t <= t) {
      if (can[ci].s.kind == odometry::SampleKind::kWheel) (void)tracker.push(can[ci].s.wheel);
      else (void)tracker.push(can[ci].s.gyro);
      ++ci;
    }
  };
  if (!frames.empty()) fusion.start(can.empty() || frames.front().t < can.front().t ? frames.front().t : can.front().t);
  for (std::size_t f = 0; f < frames.size(); ++f) {
    const Timestamp tf = frames[f].t;
    push_until(tf + tracker_config.fusion_horizon);  // what cairn-fsw's tracker holds when it fuses the frame
    replay::PgmInfo info;
    const fs::path img = a.recording / "camera0" / frames[f].file;
    if (!ok(replay::read_pgm(img.string().c_str(), lens_params.width, lens_params.height, pixels, scratch, info))) {
      std::cerr << "cannot read " << img << "\n";
      continue;
    }
    const auto t0 = std::chrono::steady_clock::now();
    const hal::ImageView view{pixels.data(), info.width, info.height, info.width};
    (void)extractor->extract(view, *features);
    const auto t1 = std::chrono::steady_clock::now();
    fusion.fuse_frame(tf, *features);
    (void)fusion.check_integrity(tf);
    const auto t2 = std::chrono::steady_clock::now();
    extract_ms += std::chrono::duration<double, std::milli>(t1 - t0).count();
    const double ms = std::chrono::duration<double, std::milli>(t2 - t1).count();
    slam_ms += ms;
    max_slam_ms = std::max(max_slam_ms, ms);
    const slam::RoverPoseEstimate e = slam->estimate();
    eval::StampedPose p;
    p.t = tf;
    p.position = e.eta_map_body.t;
    p.rotation = to_eigen_quaternion(e.eta_map_body.q).toRotationMatrix();
    out.push_back(p);
    const auto& h = slam->health();
    const auto& eh = slam->estimator().health();
    static const char* slow = std::getenv("CAIRN_SLAM_SLOW");
    static slam::RoverSlamHealth prev{};
    if (slow != nullptr && ms > std::atof(slow)) {
      std::fprintf(stderr, "slow frame %zu: %.1f ms dim %d assoc %u RB+%llu evicted+%llu created+%llu VO+%llu BP+%llu\n", f, ms,
                   slam->estimator().state().dim(), h.last_associations,
                   (unsigned long long)(h.rigid_bodies_created - prev.rigid_bodies_created),
                   (unsigned long long)(h.evicted - prev.evicted),
                   (unsigned long long)(h.landmarks_created - prev.landmarks_created),
                   (unsigned long long)(h.virtual_observations - prev.virtual_observations),
                   (unsigned long long)(h.body_point_blocks - prev.body_point_blocks));
    }
    const PointQuaternion to_world = map_to_world(tf, e.eta_map_body);
    if (trace) {
      ++tr_frames;
      PointQuaternion truth_cam = compose(compose(to_world, e.eta_map_body), extrinsic);
      truth_cam.q.normalize();
      const Eigen::Matrix3d r_wc = truth_cam.rotation();
      for (int k = 0; k < features->count; ++k) {
        const vision::Feature& ft = features->features[static_cast<std::size_t>(k)];
        const Eigen::Vector3d ray((ft.x - lens_params.cx) / lens_params.fx, (ft.y - lens_params.cy) / lens_params.fy, 1.0);
        ++tr_features;
        const int rk = rock_hit(truth_cam.t, (r_wc * ray).normalized());
        tr_features_rock += rk >= 0 ? 1 : 0;
        (rk >= 0 ? resp_rock : resp_ground).push_back(ft.response);
        static FILE* dump = std::getenv("CAIRN_SLAM_FEATURE_DUMP") ? std::fopen(std::getenv("CAIRN_SLAM_FEATURE_DUMP"), "w") : nullptr;
        if (dump != nullptr && f % 10 == 0) std::fprintf(dump, "%zu %.1f %.1f %.4g %d\n", f, ft.x, ft.y, ft.response, rk);
        if (rk >= 0) ++feat_per_rock[static_cast<std::size_t>(rk)];
      }
      for (int& v : feat_per_rock) {
        if (v > 0) {
          ++fpr_n;
          fpr_sum += v;
          fpr_max = std::max(fpr_max, v);
          fpr_ge6 += v >= 6 ? 1 : 0;
        }
        v = 0;
      }
      std::fill(per_rock.begin(), per_rock.end(), 0);
      std::fill(per_rock_all.begin(), per_rock_all.end(), 0);
      const auto& est = slam->estimator();
      for (const auto& le : est.landmarks().entries()) {
        if (le.type == estimation::LandmarkType::kRigidBody || le.id >= traced.size()) continue;
        Trace& tr = traced[le.id];
        if (le.type == estimation::LandmarkType::kInverseDepth && tr.created_frame == 0) {
          const estimation::Vector6d x6 = est.state().segment<6>(le.offset);
          const Eigen::Vector3d a = x6.head<3>();
          const Eigen::Vector3d d = (estimation::inverse_depth_point(x6) - a).normalized();
          tr.rock = rock_hit(to_world.transop(a), (to_world.rotation() * d).normalized());
          tr.created_frame = static_cast<std::uint32_t>(f + 1);
          ++tr_created;
          tr_created_rock += tr.rock >= 0 ? 1 : 0;
        }
        if (tr.created_frame == 0) continue;  // created before tracing saw it (cannot happen: traced every frame)
        if (tr.rock >= 0) ++per_rock_all[static_cast<std::size_t>(tr.rock)];
        if (le.type != estimation::LandmarkType::kXyz) continue;
        if (!tr.xyz) {
          tr.xyz = true;
          ++tr_xyz;
          tr_xyz_rock += tr.rock >= 0 ? 1 : 0;
        }
        const Eigen::Matrix3d pc = est.state().cov_block<3, 3>(le.offset, le.offset);
        const double sig = cfg.max_point_sigma_m;
        if (!le.confirmed(cfg.estimator.confirm_hits) || !(pc.diagonal().maxCoeff() <= sig * sig)) continue;
        if (!tr.candidate) {
          tr.candidate = true;
          ++tr_cand;
          tr_cand_rock += tr.rock >= 0 ? 1 : 0;
        }
        if (tr.rock >= 0) ++per_rock[static_cast<std::size_t>(tr.rock)];
      }
      const int most = per_rock.empty() ? 0 : *std::max_element(per_rock.begin(), per_rock.end());
      for (int k = 1; k <= 6; ++k) tr_frames_rock_ge[k] += most >= k ? 1 : 0;
      // The spread of the candidates of one rock (the cluster radius must hold them): their largest distance.
      for (std::size_t rk = 0; rk < rocks.size(); ++rk) {
        if (per_rock[rk] < 2) continue;
        double span = 0.0;
        std::vector<Eigen::Vector3d> pts;
        for (const auto& le : est.landmarks().entries()) {
          if (le.type != estimation::LandmarkType::kXyz || le.id >= traced.size()) continue;
          if (traced[le.id].rock == static_cast<int>(rk) && traced[le.id].candidate) {
            pts.push_back(est.state().segment<3>(le.offset));
          }
        }
        for (std::size_t i = 0; i < pts.size(); ++i) {
          for (std::size_t j = i + 1; j < pts.size(); ++j) span = std::max(span, (pts[i] - pts[j]).norm());
        }
        if (per_rock[rk] >= cfg.rigid_body.generation.window) {
          // Would the generation criterion (§3) accept this rock's points as one body?
          std::vector<int> offs;
          for (const auto& le : est.landmarks().entries()) {
            if (le.type == estimation::LandmarkType::kXyz && le.id < traced.size() &&
                traced[le.id].rock == static_cast<int>(rk) && traced[le.id].candidate) {
              offs.push_back(le.offset);
            }
          }
          const auto& st = est.state();
          const estimation::CovarianceView pv =
              estimation::CovarianceView::lower(st.cov_data(), st.leading_dimension(), st.dim());
          estimation::RigidBodyGenerationConfig any = cfg.rigid_body.generation;
          any.threshold = 1e300;
          estimation::RigidBodyGroup g;
          if (ok(estimation::select_rigid_body_group(pts, offs, pv, any, g))) {
            rock_vi.push_back(g.var_index);
          }
        }
        tr_rock_span_sum += span;
        ++tr_rock_span_n;
      }
      if (f % 150 == 0) {
        int rocks_seen = 0, pts_on = 0, most_all = 0;
        for (int v : per_rock_all) {
          rocks_seen += v > 0 ? 1 : 0;
          pts_on += v;
          most_all = std::max(most_all, v);
        }
        std::fprintf(stderr, "trace frame %zu: points on rocks %d over %d rocks (most on one: %d; candidates on one: %d)\n", f,
                     pts_on, rocks_seen, most_all, most);
      }
    }
    if (h.rigid_bodies_created > prev.rigid_bodies_created && !rocks.empty()) {
      // The newest landmark of the table is the body just created (fusion appends it).
      const auto entries = slam->estimator().landmarks().entries();
      for (std::size_t i = entries.size(); i-- > 0;) {
        if (entries[i].type != estimation::LandmarkType::kRigidBody) continue;
        PointQuaternion land;
        land.t = slam->estimator().state().segment<3>(entries[i].offset);
        land.q = slam->estimator().state().segment<4>(entries[i].offset + 3);
        const estimation::RigidBodyShape* shape = slam->estimator().rigid_body_shape(entries[i].id);
        int on = 0;
        for (int b = 0; b < shape->point_count; ++b) {
          const Eigen::Vector3d p = to_world.transop(land.transop(shape->body_points[static_cast<std::size_t>(b)]));
          double best = 1e9;
          for (const Rock& r : rocks) best = std::min(best, (r.c - p).norm() - r.r);
          on += best < 0.1 ? 1 : 0;
        }
        ++rb_seen;
        rb_on_rock += 2 * on > shape->point_count ? 1 : 0;  // most of its points on rocks
        rb_body_points += shape->point_count;
        break;
      }
    }
    if (std::getenv("CAIRN_SLAM_ROCK_STATS") != nullptr && f % 150 == 0 && !rocks.empty()) {
      int n[3] = {0, 0, 0}, on[3] = {0, 0, 0};
      for (const auto& e : slam->estimator().landmarks().entries()) {
        if (e.type == estimation::LandmarkType::kRigidBody) continue;
        const int t = static_cast<int>(e.type);
        const Eigen::Vector3d p = to_world.transop(
            e.type == estimation::LandmarkType::kXyz
                ? Eigen::Vector3d(slam->estimator().state().segment<3>(e.offset))
                : estimation::inverse_depth_point(slam->estimator().state().segment<6>(e.offset)));
        double best = 1e9;
        for (const Rock& r : rocks) best = std::min(best, (r.c - p).norm() - r.r);
        ++n[t];
        on[t] += best < 0.1 ? 1 : 0;
        if (e.type == estimation::LandmarkType::kXyz && e.confirmed(3)) n[2]++, on[2] += best < 0.1 ? 1 : 0;
      }
      std::fprintf(stderr, "frame %zu: ID %d (%d near rocks), XYZ %d (%d), confirmed XYZ %d (%d)\n", f, n[0], on[0], n[1], on[1], n[2], on[2]);
    }
    prev = h;
    if (!a.quiet && (f % 100 == 0 || f + 1 == frames.size())) {
      std::fprintf(stderr,
                   "frame %zu/%zu t %.1f pos %.2f %.2f %.2f | nf %d in_view %u assoc %u inl %u | ID %d XYZ %d RB %d "
                   "dim %d | RB created %llu VO %llu BP %llu acc %llu | rbc %u cl %llu rej %llu vi %.3g | %.1f ms\n",
                   f, frames.size(), tf.seconds_f(), p.position.x(), p.position.y(), p.position.z(), features->count,
                   h.last_in_view, h.last_associations, h.last_inliers, eh.landmarks_by_type[0],
                   eh.landmarks_by_type[1], eh.landmarks_by_type[2], slam->estimator().state().dim(),
                   (unsigned long long)h.rigid_bodies_created, (unsigned long long)h.virtual_observations,
                   (unsigned long long)h.body_point_blocks, (unsigned long long)h.rigid_body_updates_accepted,
                   h.last_rigid_body_candidates, (unsigned long long)h.rigid_body_clusters,
                   (unsigned long long)h.rigid_body_rejected, h.last_rigid_body_var_index, ms);
    }
  }
  {
    int xyz = 0, xyz_on = 0;
    double err_sum = 0;
    for (const auto& e : slam->estimator().landmarks().entries()) {
      if (e.type != estimation::LandmarkType::kXyz) continue;
      const Eigen::Vector3d p = slam->estimator().state().segment<3>(e.offset);
      double best = 1e9;
      for (const Rock& r : rocks) best = std::min(best, (r.c - p).norm() - r.r);
      ++xyz;
      xyz_on += best < 0.1 ? 1 : 0;
      err_sum += p.z();
      if (std::getenv("CAIRN_SLAM_DUMP_MAP") != nullptr) {
        const Eigen::Matrix3d c = slam->estimator().state().cov_block<3, 3>(e.offset, e.offset);
        std::fprintf(stderr, "xyz %.2f %.2f %.2f sigma %.3f %.3f %.3f dist %.1f hits %u\n", p.x(), p.y(), p.z(),
                     std::sqrt(c(0, 0)), std::sqrt(c(1, 1)), std::sqrt(c(2, 2)),
                     (p - slam->estimate().eta_map_body.t).norm(), e.hits);
      }
    }
    std::fprintf(stderr, "final map: %d XYZ points, %d within 0.1 m of a rock, mean z %.3f\n", xyz, xyz_on, xyz ? err_sum / xyz : 0.0);
  }
  if (trace) {
    std::fprintf(stderr,
                 "rock trace: features on rocks %.1f%% (%llu of %llu); landmarks created %llu, on rocks %llu (%.1f%%); "
                 "became XYZ %llu, on rocks %llu; became fusion candidates %llu, on rocks %llu; frames with a rock "
                 "holding >= 1..6 candidates: %llu %llu %llu %llu %llu %llu of %llu; mean span of a rock's candidates "
                 "%.2f m\n",
                 100.0 * tr_features_rock / std::max<std::uint64_t>(1, tr_features), (unsigned long long)tr_features_rock,
                 (unsigned long long)tr_features, (unsigned long long)tr_created, (unsigned long long)tr_created_rock,
                 100.0 * tr_created_rock / std::max<std::uint64_t>(1, tr_created), (unsigned long long)tr_xyz,
                 (unsigned long long)tr_xyz_rock, (unsigned long long)tr_cand, (unsigned long long)tr_cand_rock,
                 (unsigned long long)tr_frames_rock_ge[1], (unsigned long long)tr_frames_rock_ge[2],
                 (unsigned long long)tr_frames_rock_ge[3], (unsigned long long)tr_frames_rock_ge[4],
                 (unsigned long long)tr_frames_rock_ge[5], (unsigned long long)tr_frames_rock_ge[6],
                 (unsigned long long)tr_frames, tr_rock_span_n ? tr_rock_span_sum / tr_rock_span_n : 0.0);
  }
  if (trace) {
    const auto quantiles = [](std::vector<float>& v, const char* what) {
      if (v.empty()) return;
      std::sort(v.begin(), v.end());
      const auto q = [&](double x) { return v[static_cast<std::size_t>(x * static_cast<double>(v.size() - 1))]; };
      std::fprintf(stderr, "feature response %s: n %zu, q10 %.3g q50 %.3g q90 %.3g\n", what, v.size(), q(0.1), q(0.5), q(0.9));
    };
    if (!rock_vi.empty()) {
      std::sort(rock_vi.begin(), rock_vi.end());
      std::fprintf(stderr, "varIndex of rocks' candidate groups (frames with >= window candidates on a rock): n %zu, min %.3g, median %.3g, threshold %.3g\n",
                   rock_vi.size(), rock_vi.front(), rock_vi[rock_vi.size() / 2], cfg.rigid_body.generation.threshold);
    }
    quantiles(resp_rock, "on rocks");
    quantiles(resp_ground, "on the ground");
    std::fprintf(stderr, "features per rock in view (rock-frames with >= 1 feature): %llu, mean %.1f, max %d, >= 6: %llu\n",
                 (unsigned long long)fpr_n, fpr_n ? static_cast<double>(fpr_sum) / fpr_n : 0.0, fpr_max,
                 (unsigned long long)fpr_ge6);
  }
  if (!eval::write_tum(a.out.string(), out)) throw std::runtime_error("cannot write " + a.out.string());
  const auto& h = slam->health();
  const auto& eh = slam->estimator().health();
  std::printf("{\"frames\": %zu, \"extract_ms_mean\": %.3f, \"slam_ms_mean\": %.3f, \"slam_ms_max\": %.3f, "
              "\"rigid_bodies_created\": %llu, \"virtual_observations\": %llu, \"body_point_blocks\": %llu, "
              "\"rigid_body_updates_accepted\": %llu, \"associations\": %llu, \"landmarks_created\": %llu, "
              "\"ransac_rejected\": %llu, \"rescued\": %llu, \"gated\": %llu, \"evicted\": %llu, \"faults\": %llu, "
              "\"nis_mean\": %.3f, \"slip_steps\": %llu, \"rigid_bodies_on_rocks\": %llu, \"rigid_bodies_checked\": %llu, \"body_points_mean\": %.1f}\n",
              out.size(), extract_ms / std::max<std::size_t>(1, out.size()), slam_ms / std::max<std::size_t>(1, out.size()),
              max_slam_ms, (unsigned long long)h.rigid_bodies_created, (unsigned long long)h.virtual_observations,
              (unsigned long long)h.body_point_blocks, (unsigned long long)h.rigid_body_updates_accepted,
              (unsigned long long)h.associations, (unsigned long long)h.landmarks_created,
              (unsigned long long)h.ransac_rejected, (unsigned long long)h.rescued, (unsigned long long)h.gated,
              (unsigned long long)h.evicted, (unsigned long long)eh.faults, eh.nis_mean,
              (unsigned long long)slam->motion_model().counters().slipping, (unsigned long long)rb_on_rock,
              (unsigned long long)rb_seen, rb_seen > 0 ? rb_body_points / rb_seen : 0.0);
  return 0;
} catch (const std::exception& e) {
  std::cerr << "rover_slam_replay: " << e.what() << "\n";
  return 1;
}
