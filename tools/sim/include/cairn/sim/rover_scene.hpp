#pragma once
// The Mars-yard scene and its renderer. Ground texture is defined in world coordinates (fields of elliptical
// pebbles at hashed positions on three scales, plus low-frequency albedo noise) and every texture element is
// blurred analytically by the pixel's footprint on the ground (an anisotropic Gaussian: distance x pixel
// angle across the ray, stretched by 1/cos(incidence) along it), so corners do not flicker from frame to
// frame. Rocks are ellipsoids with their own texture in the rock frame (it moves rigidly with the rock),
// Lambertian under a fixed sun, with analytic edge coverage. Sky: uniform, no features; far ground fades into
// it. Rendering is a pure function of the pose and a noise seed: any thread count gives the same image.
#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "cairn/sim/rover_terrain.hpp"
#include "cairn/vision/lens_model.hpp"

namespace cairn::sim {

struct Rock {
  int id = 0;
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  Eigen::Vector3d radii = Eigen::Vector3d::Ones();      // semi-axes along the rock frame's x, y, z (m)
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();      // R_world_rock
  double albedo = 0.5;
  std::uint64_t texture_seed = 0;
  [[nodiscard]] double bounding_radius() const noexcept { return radii.maxCoeff(); }
};

struct SceneConfig {
  double terrain_amplitude = 0.08;  // m, bound of |h|
  double rock_density = 0.20;       // candidate rocks per m^2 over the area (before the route and overlap rejects)
  double rock_min_radius = 0.05;    // largest semi-axis of a rock: 0.1 .. 0.6 m across
  double rock_max_radius = 0.30;
  double area_margin = 14.0;        // m around the route's bounding box
  double route_clearance = 0.65;    // m between a rock's bounding sphere and the route's centre line
};

class Scene {
 public:
  // `route_xy`: the planar path (densely sampled) that rocks keep clear of.
  Scene(std::uint64_t seed, const SceneConfig& config, const Terrain& terrain,
        const std::vector<Eigen::Vector2d>& route_xy);
  // Hand-built scene (tests): the given rocks, no random ones.
  Scene(std::uint64_t seed, const Terrain& terrain, std::vector<Rock> rocks);

  [[nodiscard]] const Terrain& terrain() const noexcept { return *terrain_; }
  [[nodiscard]] const std::vector<Rock>& rocks() const noexcept { return rocks_; }
  [[nodiscard]] std::uint64_t seed() const noexcept { return seed_; }

 private:
  const Terrain* terrain_;
  std::uint64_t seed_;
  std::vector<Rock> rocks_;
};

struct RenderConfig {
  // Test switches: a plain dark ground and bright untextured rocks, for geometric checks.
  bool ground_texture = true;
  bool rock_texture = true;
  bool flat_rocks = false;  // rocks at constant radiance albedo (no sun): pixel value is linear in coverage
  double ground_albedo = 0.45;
  double pixel_noise_sigma = 2.0;  // grey levels
  double sky_grey = 215.0;
  double exposure = 320.0;         // grey levels per unit radiance
  double haze_start = 25.0;        // m: ground and rocks fade into the sky's grey between these distances
  double haze_end = 45.0;
  // Second terrain ("ripples", apply_terrain): the texture's noise and pebbles scaled by ground_contrast, plus
  // sand ripples, a sinusoid of this amplitude and wavelength whose crests run at ripple_heading_deg from x
  // (phase warped slowly so crests bend), blurred by the pixel footprint across the crests.
  double ground_contrast = 1.0;
  double ripple_amplitude = 0.0;   // albedo; 0: no ripples
  double ripple_wavelength = 0.45; // m
  double ripple_heading_deg = 30.0;
};

class Renderer {
 public:
  // Per-pixel rays come from `lens.unproject` once, here: the renderer sees through the estimator's lens.
  Renderer(const Scene& scene, const vision::LensModel& lens, const RenderConfig& config);

  [[nodiscard]] std::int32_t width() const noexcept { return width_; }
  [[nodiscard]] std::int32_t height() const noexcept { return height_; }

  // Renders the view of a camera at R_world_camera, p_world_camera into `out` (width x height, row-major),
  // with pixel noise drawn from `noise_seed` (none when the config's sigma is 0). Thread-safe (const).
  void render(const Eigen::Matrix3d& R_wc, const Eigen::Vector3d& p_wc, std::uint64_t noise_seed,
              std::uint8_t* out) const;

  // Depth (m along the ray) and whether the ray of pixel (x, y) hits the ground before any rock: for tests that
  // need the true 3-D point of a feature. Returns false for sky or rock pixels.
  [[nodiscard]] bool ground_point(const Eigen::Matrix3d& R_wc, const Eigen::Vector3d& p_wc, double u, double v,
                                  Eigen::Vector3d& point_world) const;
  // The first surface the ray of pixel (u, v) meets, ground or rock: `rock` is the rock's index, or -1 for the
  // ground. False for the sky and for rays within three pixels of a rock's silhouette (no single surface).
  [[nodiscard]] bool surface_point(const Eigen::Matrix3d& R_wc, const Eigen::Vector3d& p_wc, double u, double v,
                                   Eigen::Vector3d& point_world, int& rock) const;

 private:
  struct Tile {
    Eigen::Vector3f centre = Eigen::Vector3f::UnitZ();
    float radius = 0.0F;  // angle from centre to the farthest pixel ray of the tile
  };
  // `t` in: a first guess (the neighbouring pixel's depth), or <= 0 for none; out: the depth.
  [[nodiscard]] bool intersect_ground(const Eigen::Vector3d& o, const Eigen::Vector3d& d, double& t,
                                      Eigen::Vector3d& n) const noexcept;
  [[nodiscard]] double ground_albedo(double x, double y, const Eigen::Vector3d& d, double footprint,
                                     double cos_incidence) const noexcept;
  [[nodiscard]] double rock_albedo(const Rock& rock, const Eigen::Vector3d& p_local, double footprint) const noexcept;
  [[nodiscard]] double shade(const Eigen::Vector3d& n) const noexcept;

  const Scene* scene_;
  RenderConfig config_;
  std::int32_t width_ = 0, height_ = 0;
  std::vector<Eigen::Vector3f> bearing_;  // unit ray per pixel, camera frame
  std::vector<float> pixel_angle_;        // rad per pixel at that pixel
  std::vector<std::uint8_t> valid_;       // the lens sees this pixel
  static constexpr int kTile = 16;
  int tiles_x_ = 0, tiles_y_ = 0;
  std::vector<Tile> tiles_;
  Eigen::Vector3d sun_;
};

}  // namespace cairn::sim
