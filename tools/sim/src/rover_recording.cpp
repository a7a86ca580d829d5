#include "cairn/sim/rover_recording.hpp"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <memory>
#include <ostream>
#include <sstream>
#include <stdexcept>
#include <thread>
#include <vector>

#include <Eigen/Geometry>

#include "cairn/candump/candump.hpp"
#include "cairn/convert/recording_writer.hpp"
#include "cairn/odometry/dbc.hpp"
#include "cairn/odometry/frame_validator.hpp"
#include "cairn/sim/rover_random.hpp"
#include "cairn/vision/lens_models.hpp"

namespace cairn::sim {
namespace fs = std::filesystem;
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kGyroPeriod = 0.005;
constexpr double kWheelPeriod = 0.010;
constexpr double kWheelOffset = 0.0025;   // the wheel controller's schedule relative to the IMU's
constexpr double kAccelDelay = 0.00025;   // ACCELERATION follows GYRO_RATES by one frame time at 500 kbit/s

std::int64_t to_ns(double t) { return static_cast<std::int64_t>(std::llround(t * 1e9)); }

// A slowly varying signal in [-1, 1]: three sinusoids of incommensurate periods with seeded phases.
struct SlowNoise {
  std::array<double, 3> phase{};
  static constexpr std::array<double, 3> kPeriod{37.0, 17.3, 9.1};
  explicit SlowNoise(Rng& rng) {
    for (double& p : phase) p = rng.uniform(0.0, 2.0 * kPi);
  }
  [[nodiscard]] double operator()(double t) const noexcept {
    double s = 0.0;
    for (std::size_t i = 0; i < 3; ++i) s += std::sin(2.0 * kPi * t / kPeriod[i] + phase[i]);
    return s / 3.0;
  }
};

struct Message {
  const odometry::MessageDef* def = nullptr;
  std::vector<int> signals;
};

Message bind(const odometry::DbcTables& tables, const char* name, std::initializer_list<const char*> signals) {
  Message m;
  m.def = tables.find(name);
  if (m.def == nullptr) throw std::runtime_error(std::string("DBC has no message ") + name);
  for (const char* s : signals) {
    const int i = tables.find_signal(*m.def, s);
    if (i < 0) throw std::runtime_error(std::string("DBC message ") + name + " has no signal " + s);
    m.signals.push_back(i);
  }
  return m;
}

struct TimedFrame {
  std::int64_t time_ns;
  std::uint64_t order;
  hal::CanFrame frame;
};

class CanEncoder {
 public:
  explicit CanEncoder(const fs::path& dbc) : tables_(std::make_unique<odometry::DbcTables>()) {
    odometry::DbcParseError error;
    if (!ok(odometry::load_dbc(dbc.string().c_str(), *tables_, error))) {
      throw std::runtime_error(dbc.string() + ":" + std::to_string(error.line) + ": " + error.message.data());
    }
    if (!ok(sealer_.init(*tables_))) throw std::runtime_error(dbc.string() + ": messages lack COUNTER/CHECKSUM");
    gyro_ = bind(*tables_, "GYRO_RATES", {"GYRO_X", "GYRO_Y", "GYRO_Z", "GYRO_SATURATED"});
    accel_ = bind(*tables_, "ACCELERATION", {"ACCEL_X", "ACCEL_Y", "ACCEL_Z", "ACCEL_SATURATED"});
    wheel_ = bind(*tables_, "WHEEL_ENCODERS", {"LEFT_TICKS", "RIGHT_TICKS"});
  }

  // Vector messages: values outside the signal's range are clamped and flagged, as the sensor reports them.
  void vector(bool gyro, double t, const Eigen::Vector3d& v, std::uint8_t counter) {
    const Message& m = gyro ? gyro_ : accel_;
    std::array<odometry::SignalValue, 4> values{};
    bool clipped = false;
    for (std::size_t i = 0; i < 3; ++i) {
      const odometry::SignalDef& s = tables_->signals[static_cast<std::size_t>(m.signals[i])];
      const double x = std::clamp(v[static_cast<Eigen::Index>(i)], s.minimum, s.maximum);
      clipped = clipped || x != v[static_cast<Eigen::Index>(i)];
      values[i] = {static_cast<std::uint16_t>(m.signals[i]), x};
    }
    values[3] = {static_cast<std::uint16_t>(m.signals[3]), clipped ? 1.0 : 0.0};
    push(m, values, t, counter);
  }
  void wheels(double t, std::uint32_t left, std::uint32_t right, std::uint8_t counter) {
    const std::array<odometry::SignalValue, 2> values{{{static_cast<std::uint16_t>(wheel_.signals[0]), static_cast<double>(left)},
                                                       {static_cast<std::uint16_t>(wheel_.signals[1]), static_cast<double>(right)}}};
    push(wheel_, values, t, counter);
  }

  // Sorted by receive time (a bus delivers one frame at a time); ties keep the order of generation.
  std::size_t write(const fs::path& path) {
    std::stable_sort(frames_.begin(), frames_.end(), [](const TimedFrame& a, const TimedFrame& b) {
      return a.time_ns != b.time_ns ? a.time_ns < b.time_ns : a.order < b.order;
    });
    std::ofstream out(path, std::ios::binary);
    if (!out) throw std::runtime_error(path.string() + ": cannot write");
    candump::LineDetails details;
    details.fraction_digits = 6;  // what every can-utils version reads
    std::array<char, candump::kMaxLineLength + 1> line{};
    for (const TimedFrame& f : frames_) {
      const std::size_t n = candump::format_line(f.frame, "can0", line.data(), line.size(), &details);
      if (n == 0) throw std::runtime_error("cannot format a candump line");
      out.write(line.data(), static_cast<std::streamsize>(n));
      out.put('\n');
    }
    if (!out) throw std::runtime_error(path.string() + ": write failed");
    return frames_.size();
  }

 private:
  template <std::size_t N>
  void push(const Message& m, const std::array<odometry::SignalValue, N>& values, double t, std::uint8_t counter) {
    TimedFrame f{};
    if (!ok(odometry::encode_frame(*tables_, *m.def, values, f.frame))) {
      throw std::runtime_error(std::string("cannot encode ") + m.def->name.c_str());
    }
    if (!ok(sealer_.seal(f.frame, counter))) throw std::runtime_error("cannot seal a frame");
    // The log's resolution is 1 us.
    f.time_ns = (kRoverTimelineStartNs + to_ns(t) + 500) / 1000 * 1000;
    f.frame.time = Timestamp::from_ns(f.time_ns);
    f.order = frames_.size();
    frames_.push_back(f);
  }

  std::unique_ptr<odometry::DbcTables> tables_;
  odometry::FrameValidator sealer_;
  Message gyro_, accel_, wheel_;
  std::vector<TimedFrame> frames_;
};

std::string fmt(double v) { return convert::format_double(v); }

std::string vec3(const Eigen::Vector3d& v) {
  std::ostringstream s;
  s << '[' << fmt(v.x()) << ", " << fmt(v.y()) << ", " << fmt(v.z()) << ']';
  return s.str();
}

}  // namespace

Eigen::Matrix3d RoverGeometry::R_body_camera() const {
  const double a = camera_pitch_down_deg * kPi / 180.0;
  const double c = std::cos(a), s = std::sin(a);
  Eigen::Matrix3d R;
  // Columns: camera x (right) = -y_body; camera y (down) and z (forward) pitched down by a about y_body.
  R << 0.0, -s, c,  //
      -1.0, 0.0, 0.0,  //
      0.0, -c, -s;
  return R;
}

void check_rover_options(const RoverOptions& o) {
  if (o.preset != "mars-yard" && o.preset != "mars-yard-fisheye") {
    throw std::invalid_argument("unknown preset '" + o.preset + "' (mars-yard, mars-yard-fisheye)");
  }
  if (!o.lens.empty() && o.lens != "pinhole" && o.lens != "fisheye" && o.lens != "omni") {
    throw std::invalid_argument("unknown lens '" + o.lens + "' (pinhole, fisheye, omni)");
  }
  if (o.terrain != "mars-yard" && o.terrain != "ripples") {
    throw std::invalid_argument("unknown terrain '" + o.terrain + "' (mars-yard, ripples)");
  }
  if (!(o.speed < 0.0 || (o.speed >= 0.05 && o.speed <= 10.0))) throw std::invalid_argument("speed must be 0.05..10 m/s");
  for (const SlipEpisode& e : o.slip_episodes) {
    if (!(e.end_s - e.start_s >= 2.0 * kSlipEdgeSeconds) || !(e.over_read >= 0.0 && e.over_read <= 2.0)) {
      throw std::invalid_argument("a slip episode needs end - start >= 1 s and an over-read in [0, 2]");
    }
  }
  if (o.width < 64 || o.height < 48 || o.width > 4096 || o.height > 4096) throw std::invalid_argument("bad image size");
  if (!(o.fps > 0.0 && o.fps <= 120.0)) throw std::invalid_argument("fps must be in (0, 120]");
  if (o.threads < 1 || o.threads > 64) throw std::invalid_argument("threads must be 1..64");
  if (o.slip_episode_count < 0 || o.slip_episode_count > 100) throw std::invalid_argument("slip episodes: 0..100");
}

vision::LensParams rover_lens(const RoverOptions& o) {
  const std::string lens = !o.lens.empty() ? o.lens : (o.preset == "mars-yard-fisheye" ? "fisheye" : "pinhole");
  vision::LensParams p;
  p.width = o.width;
  p.height = o.height;
  p.cx = 0.5 * (o.width - 1);
  p.cy = 0.5 * (o.height - 1);
  const double scale = o.width / 640.0;
  if (lens == "fisheye") {
    // About 146 degrees across the width, 185 across the diagonal.
    p.kind = vision::LensKind::kKannalaBrandt;
    p.fx = p.fy = 250.0 * scale;
    p.distortion = {-0.012, 0.004, -0.0012, 0.0002, 0.0};
  } else if (lens == "omni") {
    // Mei unified model, xi = 1.2, f = 330 px: r(θ) = f sinθ/(cosθ + ξ) reaches the image's side edges at
    // θ = 101° (201° across the width), the top and bottom at 81° (162°), the corners at 118°; the model folds
    // at θ = acos(-1/ξ) = 146°, beyond every pixel. ξ > 1 is what lets the field of view pass 180°.
    p.kind = vision::LensKind::kUnifiedOmni;
    p.fx = p.fy = 330.0 * scale;
    p.xi = 1.2;
  } else {
    p.kind = vision::LensKind::kPinholeRadTan;
    p.fx = p.fy = 400.0 * scale;
  }
  return p;
}

Route scale_route_speed(const Route& route, double cruise_mps) {
  double cruise = 0.0;
  for (const RouteSegment& s : route.segments) {
    if (s.kind == RouteSegment::Kind::kStraight) cruise = std::max(cruise, s.speed);
  }
  if (!(cruise > 0.0)) throw std::invalid_argument("--speed: the route has no straight to set the cruise speed of");
  const double k = cruise_mps / cruise;
  Route r = route;
  for (RouteSegment& s : r.segments) {
    if (s.kind == RouteSegment::Kind::kStraight || s.kind == RouteSegment::Kind::kArc) s.speed *= k;
  }
  // The raised-cosine ramp's peak acceleration is (π/2) Δv / ramp_time: scaling the ramp with the speed keeps it.
  r.ramp_time = route.ramp_time * std::max(1.0, k);
  return r;
}

Route rover_route(const RoverOptions& o) {
  Route r;
  if (!o.route_file.empty()) {
    r = load_route(o.route_file);
  } else {
    r = mars_yard_route();
    r.name = o.preset;
  }
  return o.speed > 0.0 ? scale_route_speed(r, o.speed) : r;
}

void apply_terrain(RoverOptions& o, const std::string& terrain) {
  const SceneConfig scene;
  const RenderConfig render;
  if (terrain == "mars-yard") {
    o.scene.rock_density = scene.rock_density;
    o.render.ground_contrast = render.ground_contrast;
    o.render.ripple_amplitude = render.ripple_amplitude;
  } else if (terrain == "ripples") {
    // Sand sheet: rocks 10x sparser, the yard's pebbles and albedo noise at 0.3 of their contrast, and ripples
    // of 0.45 m (the albedo swing 0.05, half the yard's pebbles'): mostly straight edges, few corners, and the
    // same pattern every wavelength.
    o.scene.rock_density = 0.1 * scene.rock_density;
    o.render.ground_contrast = 0.3;
    o.render.ripple_amplitude = 0.05;
    o.render.ripple_wavelength = 0.45;
    o.render.ripple_heading_deg = 30.0;
  } else {
    throw std::invalid_argument("unknown terrain '" + terrain + "' (mars-yard, ripples)");
  }
  o.terrain = terrain;
}

std::vector<SlipEpisode> draw_slip_episodes(std::uint64_t seed, int count, double duration_s) {
  std::vector<SlipEpisode> episodes;
  if (count <= 0) return episodes;
  Rng rng(hash_combine(seed, 0x51195));
  const double start = 0.15 * duration_s, slot = 0.70 * duration_s / count;
  for (int i = 0; i < count; ++i) {
    SlipEpisode e;
    const double length = std::min(3.0 + 3.0 * rng.uniform(0.0, 1.0), 0.9 * slot);
    e.start_s = start + i * slot + (slot - length) * rng.uniform(0.0, 1.0);
    e.end_s = e.start_s + length;
    e.over_read = 0.2 + 0.3 * rng.uniform(0.0, 1.0);
    episodes.push_back(e);
  }
  return episodes;
}

std::vector<SlipEpisode> rover_slip_episodes(const RoverOptions& o, double duration_s) {
  std::vector<SlipEpisode> episodes = o.slip_episodes;
  for (const SlipEpisode& e : draw_slip_episodes(o.seed, o.slip_episode_count, duration_s)) episodes.push_back(e);
  return episodes;
}

double slip_episode_over_read(const std::vector<SlipEpisode>& episodes, double t) noexcept {
  double s = 0.0;
  for (const SlipEpisode& e : episodes) {
    if (t <= e.start_s || t >= e.end_s) continue;
    const double edge = std::min({t - e.start_s, e.end_s - t, kSlipEdgeSeconds}) / kSlipEdgeSeconds;
    s += e.over_read * 0.5 * (1.0 - std::cos(kPi * edge));
  }
  return s;
}

std::vector<Eigen::Vector2d> RoverWorld::sample_route(const Trajectory& trajectory) {
  std::vector<Eigen::Vector2d> xy;
  for (double t = 0.0; t <= trajectory.duration(); t += 0.1) xy.push_back(trajectory.planar(t));
  return xy;
}

RoverWorld::RoverWorld(const RoverOptions& o)
    : rover_(o.rover),
      route_(rover_route(o)),
      terrain_(o.seed, o.scene.terrain_amplitude),
      trajectory_(route_, terrain_, o.rover.body_height),
      scene_(o.seed, o.scene, terrain_, sample_route(trajectory_)) {}

void RoverWorld::camera_pose(double t, Eigen::Matrix3d& R_wc, Eigen::Vector3d& p_wc) const {
  const BodyPose body = trajectory_.pose(t);
  R_wc = body.R * rover_.R_body_camera();
  p_wc = body.p + body.R * rover_.t_body_camera;
}

RoverStats generate_rover_recording(const RoverOptions& o) {
  const auto wall_start = std::chrono::steady_clock::now();
  check_rover_options(o);
  RoverStats stats;
  const RoverWorld world(o);
  const Route& route = world.route();
  const Trajectory& traj = world.trajectory();
  const double T = o.duration > 0.0 ? o.duration : traj.duration();
  stats.duration_s = T;
  stats.distance_m = traj.distance(T);
  const std::vector<SlipEpisode> slip_episodes = rover_slip_episodes(o, T);
  fs::create_directories(o.out);
  const fs::path dbc = o.dbc.empty() ? fs::path(CAIRN_SOURCE_DIR) / "config" / "rover.dbc" : o.dbc;

  // ---- CAN: gyro + accelerometer at 200 Hz, wheel encoders at 100 Hz ----
  CanEncoder can(dbc);
  const SensorNoise& nz = o.noise;
  Eigen::Vector3d initial_bias;
  {
    Rng rng(hash_combine(o.seed, 0x6770));
    Rng jitter(hash_combine(o.seed, 0x717));
    Eigen::Vector3d bias(rng.normal(), rng.normal(), rng.normal());
    bias *= nz.gyro_bias_sigma;
    initial_bias = bias;
    const double walk = nz.gyro_bias_walk * std::sqrt(kGyroPeriod);
    const double white = nz.gyro_noise_density / std::sqrt(kGyroPeriod);
    const double accel_white = nz.accel_noise_density / std::sqrt(kGyroPeriod);
    const auto samples = static_cast<std::int64_t>(std::floor(T / kGyroPeriod + 1e-9));
    for (std::int64_t k = 1; k <= samples; ++k) {
      const double t = static_cast<double>(k) * kGyroPeriod;
      bias += walk * Eigen::Vector3d(rng.normal(), rng.normal(), rng.normal());
      const Eigen::Vector3d rate =
          traj.mean_body_rate(t, kGyroPeriod) + bias + white * Eigen::Vector3d(rng.normal(), rng.normal(), rng.normal());
      const Eigen::Vector3d force = traj.mean_specific_force(t, kGyroPeriod) +
                                    accel_white * Eigen::Vector3d(rng.normal(), rng.normal(), rng.normal());
      const auto counter = static_cast<std::uint8_t>(k & 0x0F);
      can.vector(true, t + jitter.uniform(-nz.can_jitter_s, nz.can_jitter_s), rate, counter);
      can.vector(false, t + kAccelDelay + jitter.uniform(-nz.can_jitter_s, nz.can_jitter_s), force, counter);
    }
  }
  Rng slip_rng(hash_combine(o.seed, 0x5119));
  const SlowNoise slip_noise(slip_rng), diff_noise(slip_rng);
  const std::uint32_t left0 = static_cast<std::uint32_t>(slip_rng.next() & 0xFFFFFF);
  const std::uint32_t right0 = static_cast<std::uint32_t>(slip_rng.next() & 0xFFFFFF);
  {
    Rng jitter(hash_combine(o.seed, 0x718));
    // Wheel surface travel: u = (1 + s) v_side, plus the skid-steer's extra left/right difference in turns.
    const double W = o.rover.track_width;
    auto surface = [&](double t, double& ul, double& ur) {
      const double v = traj.speed(t), w = traj.yaw_rate(t);
      const double turn = std::min(1.0, std::abs(w) / 0.25);
      double s = nz.slip_mean + nz.slip_variation * slip_noise(t) + nz.slip_turn * turn;
      if (!slip_episodes.empty()) s += slip_episode_over_read(slip_episodes, t);
      const double eta = nz.differential_slip * (1.0 + 0.4 * diff_noise(t));
      ul = (1.0 + s) * (v - 0.5 * w * W) - eta * 0.5 * w * W;
      ur = (1.0 + s) * (v + 0.5 * w * W) + eta * 0.5 * w * W;
    };
    constexpr double h = 0.0005;
    double Ul = 0.0, Ur = 0.0;
    const double ticks_per_m = o.rover.ticks_per_revolution / (2.0 * kPi * o.rover.wheel_radius);
    const auto samples = static_cast<std::int64_t>(std::floor((T - kWheelOffset) / kWheelPeriod + 1e-9));
    std::int64_t step = 0;
    for (std::int64_t j = 0; j <= samples; ++j) {
      const double t = kWheelOffset + static_cast<double>(j) * kWheelPeriod;
      const auto target = static_cast<std::int64_t>(std::llround(t / h));
      for (; step < target; ++step) {  // Simpson over each half-millisecond
        double l0, r0, lm, rm, l1, r1;
        surface(step * h, l0, r0);
        surface((step + 0.5) * h, lm, rm);
        surface((step + 1) * h, l1, r1);
        Ul += h / 6.0 * (l0 + 4.0 * lm + l1);
        Ur += h / 6.0 * (r0 + 4.0 * rm + r1);
      }
      // An encoder counts edges: the count is the floor of the angle in ticks, modulo 2^24.
      const auto tl = static_cast<std::int64_t>(std::floor(Ul * ticks_per_m)) + left0;
      const auto tr = static_cast<std::int64_t>(std::floor(Ur * ticks_per_m)) + right0;
      const auto wrap = [](std::int64_t v) { return static_cast<std::uint32_t>(((v % (1 << 24)) + (1 << 24)) % (1 << 24)); };
      can.wheels(t + jitter.uniform(-nz.can_jitter_s, nz.can_jitter_s), wrap(tl), wrap(tr),
                 static_cast<std::uint8_t>(j & 0x0F));
    }
  }
  stats.can_frames = can.write(o.out / "can.log");

  // ---- Ground truth at 100 Hz ----
  {
    std::vector<convert::Pose> poses;
    const auto n = static_cast<std::int64_t>(std::floor(T / 0.01 + 1e-9));
    for (std::int64_t k = 0; k <= n; ++k) {
      const double t = static_cast<double>(k) * 0.01;
      const BodyPose p = traj.pose(t);
      convert::Pose q;
      q.time_ns = kRoverTimelineStartNs + k * 10'000'000LL;
      q.p = {p.p.x(), p.p.y(), p.p.z()};
      std::array<double, 9> r{};
      for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) r[static_cast<std::size_t>(3 * i + j)] = p.R(i, j);
      q.q = convert::quaternion_from_rotation(r);
      poses.push_back(q);
    }
    convert::write_tum(o.out / "groundtruth.tum", poses);
  }

  // ---- Scene: rocks clear of the route ----
  const Scene& scene = world.scene();
  stats.rocks = scene.rocks().size();
  {
    std::ofstream f(o.out / "rocks.csv");
    f << "id,x,y,z,radius_x,radius_y,radius_z,qw,qx,qy,qz,albedo\n";
    for (const Rock& r : scene.rocks()) {
      const Eigen::Quaterniond q(r.R);
      f << r.id << ',' << fmt(r.centre.x()) << ',' << fmt(r.centre.y()) << ',' << fmt(r.centre.z()) << ','
        << fmt(r.radii.x()) << ',' << fmt(r.radii.y()) << ',' << fmt(r.radii.z()) << ',' << fmt(q.w()) << ','
        << fmt(q.x()) << ',' << fmt(q.y()) << ',' << fmt(q.z()) << ',' << fmt(r.albedo) << '\n';
    }
    if (!f) throw std::runtime_error("cannot write rocks.csv");
  }
  {
    std::ofstream f(o.out / "route.csv");
    f << "index,type,t_start_s,t_end_s,x_start,y_start,yaw_start_deg,length_m,radius_m,angle_deg,speed_mps,"
         "rate_dps,duration_s\n";
    const std::vector<double>& st = traj.segment_times();
    for (std::size_t i = 0; i < route.segments.size(); ++i) {
      const RouteSegment& s = route.segments[i];
      const Eigen::Vector2d p = traj.planar(st[i]);
      f << i << ',' << name(s.kind) << ',' << fmt(st[i]) << ',' << fmt(st[i + 1]) << ',' << fmt(p.x()) << ','
        << fmt(p.y()) << ',' << fmt(traj.yaw(st[i]) * 180.0 / kPi) << ','
        << fmt(s.command_speed() * s.command_duration()) << ',' << fmt(s.radius) << ',' << fmt(s.angle * 180.0 / kPi)
        << ',' << fmt(s.speed) << ',' << fmt(s.rate * 180.0 / kPi) << ',' << fmt(s.command_duration()) << '\n';
    }
    std::ofstream y(o.out / "route.yaml");
    y << "# the route of this recording (cairn-sim rover --route reads it back)\n" << route_yaml(route);
    if (!f || !y) throw std::runtime_error("cannot write route.csv");
  }

  // ---- Camera ----
  const vision::LensParams lens_params = rover_lens(o);
  const Eigen::Matrix3d R_bc = o.rover.R_body_camera();
  const Eigen::Vector3d t_bc = o.rover.t_body_camera;
  if (o.camera) {
    vision::LensStorage lens;
    if (!ok(vision::make_lens(lens_params, lens))) throw std::runtime_error("invalid lens parameters");
    const Renderer renderer(scene, *lens.get(), o.render);
    convert::CameraWriter writer(o.out, nullptr, 0);
    const auto frames = static_cast<std::int64_t>(std::floor(T * o.fps + 1e-9)) + 1;
    Rng jitter(hash_combine(o.seed, 0xca3));
    const std::size_t npix = static_cast<std::size_t>(o.width) * static_cast<std::size_t>(o.height);
    const int threads = o.threads;
    const std::int64_t batch = 4 * threads;
    std::vector<std::vector<std::uint8_t>> images(static_cast<std::size_t>(batch), std::vector<std::uint8_t>(npix));
    const auto render_start = std::chrono::steady_clock::now();
    std::int64_t next_report = 0;
    for (std::int64_t b0 = 0; b0 < frames; b0 += batch) {
      const std::int64_t nb = std::min(batch, frames - b0);
      auto work = [&](int tid) {
        for (std::int64_t k = tid; k < nb; k += threads) {
          const double t = static_cast<double>(b0 + k) / o.fps;
          Eigen::Matrix3d R_wc;
          Eigen::Vector3d p_wc;
          world.camera_pose(t, R_wc, p_wc);
          renderer.render(R_wc, p_wc, hash3(o.seed, b0 + k, 0xf4a3e), images[static_cast<std::size_t>(k)].data());
        }
      };
      std::vector<std::thread> pool;
      for (int i = 1; i < threads; ++i) pool.emplace_back(work, i);
      work(0);
      for (std::thread& th : pool) th.join();
      for (std::int64_t k = 0; k < nb; ++k) {
        const std::int64_t index = b0 + k;
        const std::int64_t stamp = kRoverTimelineStartNs + to_ns(static_cast<double>(index) / o.fps) +
                                   to_ns(jitter.uniform(-nz.camera_jitter_s, nz.camera_jitter_s));
        writer.add_gray8(stamp, o.width, o.height, images[static_cast<std::size_t>(k)]);
      }
      const std::int64_t done = b0 + nb;
      if (o.progress != nullptr && (done >= next_report || done == frames)) {
        const double el = std::chrono::duration<double>(std::chrono::steady_clock::now() - render_start).count();
        char line[160];
        std::snprintf(line, sizeof(line), "cairn-sim: rendered %lld/%lld frames (%.0f%%), %.1f frames/s\n",
                      static_cast<long long>(done), static_cast<long long>(frames), 100.0 * done / frames,
                      done / std::max(el, 1e-9));
        *o.progress << line << std::flush;
        next_report = done + std::max<std::int64_t>(1, frames / 20);
      }
    }
    writer.finish();
    stats.frames = writer.count();
    stats.render_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - render_start).count();
  }

  // ---- recording.yaml ----
  convert::RecordingDescription d;
  d.writer = "cairn-sim rover";
  d.dataset = "rover";
  d.source = "cairn-sim rover";
  d.sequence = route.name + "-seed" + std::to_string(o.seed);
  d.body_frame = "rover body: origin on the axle midpoint 0.15 m above the ground (along the terrain normal), "
                 "x forward, y left, z up";
  d.world_frame = "simulated Mars yard: z up (gravity along -z), z = 0 the mean ground level, origin below the "
                  "route's first contact point, x along the initial heading";
  d.groundtruth_of = "body";
  d.camera.width = o.width;
  d.camera.height = o.height;
  d.camera.rate_hz = o.fps;
  d.camera.lens_model = lens_params.kind == vision::LensKind::kKannalaBrandt ? "equidistant"
                        : lens_params.kind == vision::LensKind::kUnifiedOmni ? "omni"
                                                                             : "pinhole";
  d.camera.intrinsics = {lens_params.fx, lens_params.fy, lens_params.cx, lens_params.cy};
  d.camera.xi = lens_params.xi;
  if (lens_params.kind == vision::LensKind::kKannalaBrandt) {
    d.camera.distortion_model = "equidistant";
    d.camera.distortion.assign(lens_params.distortion.begin(), lens_params.distortion.begin() + 4);
  } else {
    d.camera.distortion_model = "none";
  }
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) d.camera.T_body_camera[static_cast<std::size_t>(4 * i + j)] = R_bc(i, j);
    d.camera.T_body_camera[static_cast<std::size_t>(4 * i + 3)] = t_bc[i];
  }
  d.can_log = "can.log";
  d.can_dbc = "config/rover.dbc";
  d.can_messages = {"GYRO_RATES", "ACCELERATION", "WHEEL_ENCODERS"};
  d.notes = o.camera ? "synthetic; camera0 exposure times are on the regular frame grid, the timestamps carry the "
                       "jitter given under rover.timing"
                     : "synthetic; written without camera frames (--no-camera): camera0 is described but absent";
  std::ostringstream y;
  const Route& r = route;
  y << "rover:  # provenance of the simulation (cairn-sim rover); config/rover.yaml holds the same rover\n"
    << "  generator: cairn-sim rover\n"
    << "  seed: " << o.seed << "\n"
    << "  preset: " << o.preset << "\n"
    << "  wheel_radius: " << fmt(o.rover.wheel_radius) << "  # m\n"
    << "  track_width: " << fmt(o.rover.track_width) << "  # m, skid-steer\n"
    << "  ticks_per_revolution: " << o.rover.ticks_per_revolution << "\n"
    << "  body_height: " << fmt(o.rover.body_height) << "  # m\n"
    << "  initial_ticks: [" << left0 << ", " << right0 << "]  # left, right\n"
    << "  duration_s: " << fmt(T) << "\n"
    << "  distance_m: " << fmt(stats.distance_m) << "\n"
    << "  timeline_start_ns: " << kRoverTimelineStartNs << "\n"
    << "  terrain_amplitude_m: " << fmt(o.scene.terrain_amplitude) << "\n"
    << "  rocks: " << stats.rocks << "  # rocks.csv: centre, semi-axes, orientation (w x y z of R_world_rock)\n"
    << "  rocks_file: rocks.csv\n"
    << "  route_file: route.yaml  # segments; route.csv: the same with start times and poses\n"
    << "  route:\n"
    << "    name: " << r.name << "\n"
    << "    ramp_time_s: " << fmt(r.ramp_time) << "\n"
    << "    segments: " << r.segments.size() << "\n"
    << "  gyro: {initial_bias_sigma: " << fmt(nz.gyro_bias_sigma) << ", bias_random_walk: " << fmt(nz.gyro_bias_walk)
    << ", noise_density: " << fmt(nz.gyro_noise_density) << ", initial_bias: " << vec3(initial_bias)
    << "}  # rad/s, rad/s^2/sqrt(Hz), rad/s/sqrt(Hz), rad/s\n"
    << "  accel: {noise_density: " << fmt(nz.accel_noise_density) << ", gravity: 9.80665}  # m/s^2/sqrt(Hz)\n"
    << "  slip: {mean: " << fmt(nz.slip_mean) << ", variation: " << fmt(nz.slip_variation)
    << ", turn: " << fmt(nz.slip_turn) << ", differential: " << fmt(nz.differential_slip)
    << "}  # wheels turn (1 + s) x the true travel\n"
    << "  timing: {can_jitter_s: " << fmt(nz.can_jitter_s) << ", camera_jitter_s: " << fmt(nz.camera_jitter_s)
    << "}  # uniform +-\n"
    << "  camera_pixel_noise_sigma: " << fmt(o.render.pixel_noise_sigma) << "  # grey levels\n";
  // Written only when they differ from the defaults, so that the default recording stays byte-identical.
  if (o.terrain != "mars-yard") {
    y << "  terrain: {name: " << o.terrain << ", rock_density: " << fmt(o.scene.rock_density)
      << ", ground_contrast: " << fmt(o.render.ground_contrast) << ", ripple_amplitude: "
      << fmt(o.render.ripple_amplitude) << ", ripple_wavelength_m: " << fmt(o.render.ripple_wavelength)
      << ", ripple_heading_deg: " << fmt(o.render.ripple_heading_deg) << "}\n";
  }
  if (o.speed > 0.0) y << "  cruise_speed_mps: " << fmt(o.speed) << "  # the route's speeds scaled to it (route.yaml)\n";
  if (!slip_episodes.empty()) {
    y << "  slip_episodes:  # extra over-read of both wheels' travel, raised-cosine edges of " << fmt(kSlipEdgeSeconds)
      << " s\n";
    for (const SlipEpisode& e : slip_episodes) {
      y << "    - {start_s: " << fmt(e.start_s) << ", end_s: " << fmt(e.end_s) << ", over_read: " << fmt(e.over_read)
        << "}\n";
    }
  }
  d.extra_yaml = y.str();
  convert::write_recording_yaml(o.out / "recording.yaml", d);
  stats.total_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_start).count();
  return stats;
}

}  // namespace cairn::sim
