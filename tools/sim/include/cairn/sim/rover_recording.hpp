#pragma once
// `cairn-sim rover`: a synthetic Mars-yard drive written as a cairn recording (docs/recording-format.md):
// can.log (WHEEL_ENCODERS, GYRO_RATES, ACCELERATION of config/rover.dbc, sealed with counter and CRC),
// camera0/ (rendered mono8 PGM frames), groundtruth.tum (body pose, 100 Hz), recording.yaml with a `rover:`
// provenance block, and rocks.csv / route.csv / route.yaml for plots. Ground tool: allocates, throws.
#include <cstdint>
#include <filesystem>
#include <iosfwd>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "cairn/sim/rover_route.hpp"
#include "cairn/sim/rover_scene.hpp"
#include "cairn/vision/lens_model.hpp"

namespace cairn::sim {

// The simulated rover; config/rover.yaml must hold the same values.
struct RoverGeometry {
  double wheel_radius = 0.15;       // m
  double track_width = 0.60;        // m, left/right wheel centres (skid-steer)
  int ticks_per_revolution = 4096;
  double body_height = 0.15;        // body origin (axle midpoint) above the ground, m
  Eigen::Vector3d t_body_camera{0.30, 0.0, 0.85};
  double camera_pitch_down_deg = 20.0;
  [[nodiscard]] Eigen::Matrix3d R_body_camera() const;  // camera z forward, x right, y down -> body
};

struct SensorNoise {
  double gyro_bias_sigma = 0.002;       // rad/s per axis, initial bias drawn per seed
  double gyro_bias_walk = 2e-5;         // rad/s^2/sqrt(Hz)
  double gyro_noise_density = 1.7e-4;   // rad/s/sqrt(Hz)
  double accel_noise_density = 2e-3;    // m/s^2/sqrt(Hz)
  double slip_mean = 0.01;              // wheels turn (1 + s) x the true travel
  double slip_variation = 0.006;        // slow variation of s about its mean (amplitude)
  double slip_turn = 0.015;             // extra s at full turn rate
  double differential_slip = 0.05;      // extra left/right difference in turns, as a fraction of the yaw rate's
  double can_jitter_s = 2e-4;           // receive time jitter, uniform +-
  double camera_jitter_s = 1e-3;        // exposure timestamp jitter, uniform +-
};

// A wheel-slip episode (sand): both wheels' surface travel over-reads the true travel by `over_read` (0.3: the
// encoders count 30 % more than the rover moved) between start_s and end_s, with raised-cosine edges of
// kSlipEdgeSeconds inside that interval.
struct SlipEpisode {
  double start_s = 0.0;
  double end_s = 0.0;
  double over_read = 0.0;
};
inline constexpr double kSlipEdgeSeconds = 0.5;

// N episodes of 3-6 s with over-reads of 20-50 %, one in each of N equal slots of [0.15 T, 0.85 T] (drawn from
// the seed; no two overlap). The extra over-read an episode list gives at time t (0 outside every episode).
[[nodiscard]] std::vector<SlipEpisode> draw_slip_episodes(std::uint64_t seed, int count, double duration_s);
[[nodiscard]] double slip_episode_over_read(const std::vector<SlipEpisode>& episodes, double t) noexcept;

struct RoverOptions {
  std::filesystem::path out;
  std::uint64_t seed = 1;
  double duration = -1.0;               // s; < 0: the route's full length
  std::string preset = "mars-yard";     // mars-yard | mars-yard-fisheye
  std::filesystem::path route_file;     // empty: the preset's route
  std::int32_t width = 640;
  std::int32_t height = 480;
  double fps = 15.0;
  std::string lens = "";                // pinhole | fisheye | omni; empty: the preset's
  double speed = -1.0;                  // m/s: the route's cruise (fastest straight) speed; < 0: the route's own
  std::string terrain = "mars-yard";    // mars-yard | ripples (apply_terrain sets the scene and texture)
  std::vector<SlipEpisode> slip_episodes;  // extra wheel over-read episodes on the CAN side (none by default)
  int slip_episode_count = 0;           // more episodes, drawn by draw_slip_episodes over the recording's length
  int threads = 2;
  bool camera = true;                   // false: CAN and ground truth only
  std::filesystem::path dbc;            // empty: config/rover.dbc of the source tree
  std::ostream* progress = nullptr;
  RoverGeometry rover;
  SensorNoise noise;
  SceneConfig scene;
  RenderConfig render;
};

struct RoverStats {
  double duration_s = 0.0;
  double distance_m = 0.0;
  std::size_t frames = 0;
  std::size_t can_frames = 0;
  std::size_t rocks = 0;
  double render_seconds = 0.0;
  double total_seconds = 0.0;
};

// Recording start on its timeline (ns): every time in the recording is 1000 s + simulation time.
inline constexpr std::int64_t kRoverTimelineStartNs = 1'000'000'000'000LL;

// The camera lens of the options (preset + overrides): pinhole fx = fy = 400 (scaled with the width),
// Kannala-Brandt equidistant, or a Mei unified omnidirectional camera of more than 180 degrees across.
[[nodiscard]] vision::LensParams rover_lens(const RoverOptions& options);
// The route of the options: route_file when given, else the preset's; with `speed` set, scaled to it.
[[nodiscard]] Route rover_route(const RoverOptions& options);
// The route with its straight and arc speeds scaled so that its fastest straight runs at `cruise_mps`; above
// the route's own speed the ramp time grows in proportion, so the peak acceleration stays the route's.
[[nodiscard]] Route scale_route_speed(const Route& route, double cruise_mps);
// Sets options.terrain and the scene and texture parameters of that terrain: "mars-yard" (the defaults) or
// "ripples" (sand: 1/10 of the rocks, the Mars-yard texture at 0.3 of its contrast under periodic ripples).
// Throws std::invalid_argument for another name.
void apply_terrain(RoverOptions& options, const std::string& terrain);
// Throws std::invalid_argument for an unknown preset or lens.
void check_rover_options(const RoverOptions& options);

// The simulated world of a set of options: route, terrain, motion and scene, exactly as the generator builds
// them (tests render and check frames with it).
class RoverWorld {
 public:
  explicit RoverWorld(const RoverOptions& options);
  RoverWorld(const RoverWorld&) = delete;
  RoverWorld& operator=(const RoverWorld&) = delete;

  [[nodiscard]] const Route& route() const noexcept { return route_; }
  [[nodiscard]] const Terrain& terrain() const noexcept { return terrain_; }
  [[nodiscard]] const Trajectory& trajectory() const noexcept { return trajectory_; }
  [[nodiscard]] const Scene& scene() const noexcept { return scene_; }
  // R_world_camera and the camera's position at simulation time t.
  void camera_pose(double t, Eigen::Matrix3d& R_wc, Eigen::Vector3d& p_wc) const;

 private:
  static std::vector<Eigen::Vector2d> sample_route(const Trajectory& trajectory);
  RoverGeometry rover_;
  Route route_;
  Terrain terrain_;
  Trajectory trajectory_;
  Scene scene_;
};

// The slip episodes of a recording of length duration_s: the listed ones, then the drawn ones.
[[nodiscard]] std::vector<SlipEpisode> rover_slip_episodes(const RoverOptions& options, double duration_s);

RoverStats generate_rover_recording(const RoverOptions& options);

}  // namespace cairn::sim
