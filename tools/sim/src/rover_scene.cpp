#include "cairn/sim/rover_scene.hpp"

#include <algorithm>
#include <array>
#include <cmath>

#include <Eigen/Geometry>

#include "cairn/sim/rover_random.hpp"

namespace cairn::sim {
namespace {

constexpr double kPi = 3.14159265358979323846;

double smoothstep(double e0, double e1, double x) noexcept {
  const double t = std::clamp((x - e0) / (e1 - e0), 0.0, 1.0);
  return t * t * (3.0 - 2.0 * t);
}

// 16-bit fields of a hash as uniforms in [0, 1).
double field(std::uint64_t h, int i) noexcept {
  return static_cast<double>((h >> (16 * i)) & 0xFFFF) * (1.0 / 65536.0);
}

// A field of pebbles, one candidate per square cell: soft elliptical Gaussians (broad albedo patches) or
// angular fragments, rectangles with sharp corners (what FAST and Harris respond to best). Both are blurred
// exactly (Gaussian) or nearly (rectangle: the footprint's variance along each side) by the pixel footprint.
struct BlobLayer {
  double cell;
  double size_min, size_max;  // Gaussian: minor-axis sigma; rectangle: half the shorter side (m)
  double aspect_max;          // major / minor
  double amp_min, amp_max;    // albedo change, dark or bright
  double presence;            // probability that a cell has a pebble
  bool rectangle;
  std::uint64_t salt;
};

// A rectangle's half-diagonal plus three footprint sigmas stays within 0.75 of a cell, the nearest distance
// of a pebble outside the 2x2 cells evaluated (see ground_albedo), until the layer fades out.
constexpr std::array<BlobLayer, 3> kGroundLayers{{
    {0.60, 0.045, 0.080, 1.5, 0.08, 0.18, 0.75, false, 0x1001},
    {0.22, 0.020, 0.036, 1.6, 0.14, 0.30, 0.85, true, 0x1002},
    {0.08, 0.007, 0.013, 1.6, 0.12, 0.26, 0.85, true, 0x1003},
}};

// P(X < x) for a standard normal X.
double normal_cdf(double x) noexcept { return 0.5 * std::erfc(-x * 0.7071067811865476); }

// The box [-a, a] blurred by a Gaussian of sigma s, at u.
double blurred_box(double u, double a, double s) noexcept {
  const double au = std::abs(u);
  if (au >= a + 5.0 * s) return 0.0;
  if (au <= a - 5.0 * s) return 1.0;
  return normal_cdf((u + a) / s) - normal_cdf((u - a) / s);
}

struct NoiseOctave {
  double wavelength;
  double amplitude;
  std::uint64_t salt;
};
constexpr std::array<NoiseOctave, 3> kGroundNoise{{{3.0, 0.10, 0x2001}, {0.9, 0.07, 0x2002}, {0.3, 0.05, 0x2003}}};
struct RockFacets {
  double cell;                // m, in the rock frame
  double half_min, half_max;  // half side of a box (m)
  double amp_min, amp_max;    // albedo change, dark or bright
  double presence;
  std::uint64_t salt;
};
// Half sides up to 0.36 of a cell: with the fade below 0.12 cell of blur, a box stays within the 2x2x2 cells
// evaluated (0.75 of a cell, as for the ground's pebbles).
constexpr std::array<RockFacets, 2> kRockFacets{{{0.16, 0.040, 0.058, 0.18, 0.32, 0.9, 0x3101},
                                                 {0.07, 0.017, 0.025, 0.18, 0.32, 0.9, 0x3102}}};
constexpr std::array<NoiseOctave, 3> kRockNoise{{{0.20, 0.16, 0x3001}, {0.07, 0.14, 0x3002}, {0.025, 0.10, 0x3003}}};

double quintic(double t) noexcept { return t * t * t * (t * (t * 6.0 - 15.0) + 10.0); }

double lattice(std::uint64_t seed, std::int64_t i, std::int64_t j) noexcept {
  return 2.0 * unit_double(hash3(seed, i, j)) - 1.0;
}

// Value noise in [-1, 1] on a lattice of spacing 1 (quintic interpolation: C2, no grid creases).
double value_noise2(std::uint64_t seed, double x, double y) noexcept {
  const double fx = std::floor(x), fy = std::floor(y);
  const auto i = static_cast<std::int64_t>(fx), j = static_cast<std::int64_t>(fy);
  const double u = quintic(x - fx), v = quintic(y - fy);
  const double a = lattice(seed, i, j), b = lattice(seed, i + 1, j);
  const double c = lattice(seed, i, j + 1), d = lattice(seed, i + 1, j + 1);
  return (a + (b - a) * u) * (1.0 - v) + (c + (d - c) * u) * v;
}

double value_noise3(std::uint64_t seed, double x, double y, double z) noexcept {
  const double fz = std::floor(z);
  const auto k = static_cast<std::int64_t>(fz);
  const double w = quintic(z - fz);
  const double n0 = value_noise2(hash_combine(seed, static_cast<std::uint64_t>(k)), x, y);
  const double n1 = value_noise2(hash_combine(seed, static_cast<std::uint64_t>(k + 1)), x, y);
  return n0 + (n1 - n0) * w;
}

// Attenuation of a sinusoid-like detail of this wavelength by a Gaussian blur of sigma `blur`.
double blur_gain(double wavelength, double blur) noexcept {
  const double k = 2.0 * kPi * blur / wavelength;
  return std::exp(-0.5 * k * k);
}

}  // namespace

Scene::Scene(std::uint64_t seed, const Terrain& terrain, std::vector<Rock> rocks)
    : terrain_(&terrain), seed_(seed), rocks_(std::move(rocks)) {}

Scene::Scene(std::uint64_t seed, const SceneConfig& config, const Terrain& terrain,
             const std::vector<Eigen::Vector2d>& route_xy)
    : terrain_(&terrain), seed_(seed) {
  Eigen::Vector2d lo(1e9, 1e9), hi(-1e9, -1e9);
  for (const Eigen::Vector2d& p : route_xy) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  lo.array() -= config.area_margin;
  hi.array() += config.area_margin;
  const Eigen::Vector2d size = hi - lo;
  const auto candidates = static_cast<int>(config.rock_density * size.x() * size.y());
  Rng rng(hash_combine(seed, 0x50c45));
  for (int i = 0; i < candidates; ++i) {
    Rock r;
    const double x = lo.x() + size.x() * rng.uniform();
    const double y = lo.y() + size.y() * rng.uniform();
    // Many small rocks, few large: the largest semi-axis is skewed towards the minimum.
    const double u = rng.uniform();
    const double a = config.rock_min_radius + (config.rock_max_radius - config.rock_min_radius) * u * u;
    r.radii = Eigen::Vector3d(a, a * rng.uniform(0.6, 1.0), a * rng.uniform(0.45, 0.8));
    const double yaw = rng.uniform(0.0, 2.0 * kPi);
    const double tilt_x = rng.uniform(-0.25, 0.25), tilt_y = rng.uniform(-0.25, 0.25);
    r.R = (Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) * Eigen::AngleAxisd(tilt_x, Eigen::Vector3d::UnitX()) *
           Eigen::AngleAxisd(tilt_y, Eigen::Vector3d::UnitY()))
              .toRotationMatrix();
    // Partly buried: the centre sits 10-45% of the vertical semi-axis above the local ground.
    r.centre = Eigen::Vector3d(x, y, terrain.height(x, y) + r.radii.z() * rng.uniform(0.10, 0.45));
    r.albedo = rng.uniform(0.38, 0.62);
    r.texture_seed = rng.next();
    const double bound = r.bounding_radius();
    bool keep = true;
    for (const Eigen::Vector2d& p : route_xy) {
      if ((p - Eigen::Vector2d(x, y)).squaredNorm() < (bound + config.route_clearance) * (bound + config.route_clearance)) {
        keep = false;
        break;
      }
    }
    for (std::size_t k = 0; keep && k < rocks_.size(); ++k) {
      const double d = bound + rocks_[k].bounding_radius() + 0.05;
      if ((rocks_[k].centre - r.centre).head<2>().squaredNorm() < d * d) keep = false;
    }
    if (!keep) continue;
    r.id = static_cast<int>(rocks_.size());
    rocks_.push_back(r);
  }
}

Renderer::Renderer(const Scene& scene, const vision::LensModel& lens, const RenderConfig& config)
    : scene_(&scene), config_(config) {
  const vision::LensParams& p = lens.params();
  width_ = p.width;
  height_ = p.height;
  const std::size_t n = static_cast<std::size_t>(width_) * static_cast<std::size_t>(height_);
  bearing_.assign(n, Eigen::Vector3f::UnitZ());
  pixel_angle_.assign(n, 0.0F);
  valid_.assign(n, 0);
  std::vector<Eigen::Vector3d> b(n, Eigen::Vector3d::UnitZ());
  for (std::int32_t y = 0; y < height_; ++y) {
    for (std::int32_t x = 0; x < width_; ++x) {
      const std::size_t i = static_cast<std::size_t>(y) * width_ + x;
      Eigen::Vector3d ray;
      if (ok(lens.unproject(Eigen::Vector2d(x, y), ray))) {
        Eigen::Vector2d back;
        // Only pixels that project back onto themselves: the lens's valid field of view.
        if (ok(lens.project(ray, back)) && (back - Eigen::Vector2d(x, y)).norm() < 1e-3) {
          b[i] = ray.normalized();
          valid_[i] = 1;
        }
      }
    }
  }
  for (std::int32_t y = 0; y < height_; ++y) {
    for (std::int32_t x = 0; x < width_; ++x) {
      const std::size_t i = static_cast<std::size_t>(y) * width_ + x;
      bearing_[i] = b[i].cast<float>();
      if (!valid_[i]) continue;
      // Angular pixel size from the neighbours (the geometric mean of both directions).
      Eigen::Vector3d bx, by;
      Eigen::Vector2d uv(x, y);
      const bool okx = ok(lens.unproject(uv + Eigen::Vector2d(x + 1 < width_ ? 1 : -1, 0), bx));
      const bool oky = ok(lens.unproject(uv + Eigen::Vector2d(0, y + 1 < height_ ? 1 : -1), by));
      const double ax = okx ? std::acos(std::clamp(bx.normalized().dot(b[i]), -1.0, 1.0)) : 0.0;
      const double ay = oky ? std::acos(std::clamp(by.normalized().dot(b[i]), -1.0, 1.0)) : 0.0;
      pixel_angle_[i] = static_cast<float>(std::sqrt(std::max(ax * ay, 1e-12)));
    }
  }
  tiles_x_ = (width_ + kTile - 1) / kTile;
  tiles_y_ = (height_ + kTile - 1) / kTile;
  tiles_.resize(static_cast<std::size_t>(tiles_x_ * tiles_y_));
  for (int ty = 0; ty < tiles_y_; ++ty) {
    for (int tx = 0; tx < tiles_x_; ++tx) {
      Eigen::Vector3d sum = Eigen::Vector3d::Zero();
      const int x0 = tx * kTile, y0 = ty * kTile, x1 = std::min(x0 + kTile, width_), y1 = std::min(y0 + kTile, height_);
      for (int y = y0; y < y1; ++y)
        for (int x = x0; x < x1; ++x) sum += b[static_cast<std::size_t>(y) * width_ + x];
      const Eigen::Vector3d c = sum.normalized();
      double r = 0.0;
      for (int y = y0; y < y1; ++y)
        for (int x = x0; x < x1; ++x) {
          const std::size_t i = static_cast<std::size_t>(y) * width_ + x;
          r = std::max(r, std::acos(std::clamp(c.dot(b[i]), -1.0, 1.0)) + 0.5 * pixel_angle_[i]);
        }
      tiles_[static_cast<std::size_t>(ty * tiles_x_ + tx)] = {c.cast<float>(), static_cast<float>(r)};
    }
  }
  const double el = 35.0 * kPi / 180.0, az = 120.0 * kPi / 180.0;
  sun_ = Eigen::Vector3d(std::cos(el) * std::cos(az), std::cos(el) * std::sin(az), std::sin(el));
}

bool Renderer::intersect_ground(const Eigen::Vector3d& o, const Eigen::Vector3d& d, double& t,
                                Eigen::Vector3d& n) const noexcept {
  if (d.z() > -1e-4) return false;
  const Terrain& terrain = scene_->terrain();
  // Newton on f(t) = o_z + t d_z - h(o + t d), from the guess or the plane z = 0; the ground is nearly flat,
  // so one to three steps reach 1e-6 m well inside the haze distance.
  if (!(t > 0.0) || t > 1e4) t = o.z() / -d.z();
  double gx = 0.0, gy = 0.0;
  for (int it = 0; it < 4; ++it) {
    const double x = o.x() + t * d.x(), y = o.y() + t * d.y();
    const double h = terrain.height_gradient(x, y, gx, gy);
    const double f = o.z() + t * d.z() - h;
    const double df = d.z() - gx * d.x() - gy * d.y();
    if (df > -1e-6) return false;  // grazing: the ray runs along the ground
    const double step = f / df;
    t -= step;
    // Quadratic convergence: with |h''| |d_xy|^2 / |df| below ~1 here, the error after a step below 1 mm is
    // below 1e-6 m.
    if (std::abs(step) < 1e-3) break;
  }
  if (!(t > 0.0) || t > config_.haze_end + 10.0) return false;
  n = Eigen::Vector3d(-gx, -gy, 1.0).normalized();
  return true;
}

double Renderer::shade(const Eigen::Vector3d& n) const noexcept {
  return 0.35 + 0.75 * std::max(0.0, n.dot(sun_));
}

double Renderer::ground_albedo(double x, double y, const Eigen::Vector3d& d, double f, double c) const noexcept {
  double albedo = config_.ground_albedo;
  if (!config_.ground_texture) return albedo;
  const std::uint64_t seed = scene_->seed();
  // Footprint covariance on the ground: f^2 across the ray, f^2 / c^2 along its horizontal direction e.
  const double dh = std::hypot(d.x(), d.y());
  const double ex = dh > 1e-9 ? d.x() / dh : 1.0, ey = dh > 1e-9 ? d.y() / dh : 0.0;
  const double f2 = f * f;
  const double stretch = f2 * (1.0 / (c * c) - 1.0);
  const double fxx = f2 + stretch * ex * ex, fxy = stretch * ex * ey, fyy = f2 + stretch * ey * ey;
  const double blur_along = std::sqrt(f2 + stretch);
  // The Mars yard's texture is scaled by ground_contrast (1 there: the product is exact, the image unchanged).
  const double contrast = config_.ground_contrast;
  for (const NoiseOctave& o : kGroundNoise) {
    const double g = blur_gain(o.wavelength, blur_along);
    if (g < 1e-3) continue;
    albedo += contrast * o.amplitude * g * value_noise2(hash_combine(seed, o.salt), x / o.wavelength, y / o.wavelength);
  }
  if (config_.ripple_amplitude > 0.0) {
    // Sand ripples: the sinusoid blurred by the footprint's spread across the crests (a Gaussian's transfer).
    const double h = config_.ripple_heading_deg * kPi / 180.0;
    const double nx = -std::sin(h), ny = std::cos(h);  // normal to the crests
    const double across = std::sqrt(nx * nx * fxx + 2.0 * nx * ny * fxy + ny * ny * fyy);
    const double g = blur_gain(config_.ripple_wavelength, across);
    if (g >= 1e-3) {
      const double warp = 1.2 * value_noise2(hash_combine(seed, 0x2101), x / 4.0, y / 4.0);
      albedo += config_.ripple_amplitude * g *
                std::sin(2.0 * kPi * (nx * x + ny * y) / config_.ripple_wavelength + warp);
    }
  }
  for (const BlobLayer& L : kGroundLayers) {
    // Beyond a sixth of a cell of blur the layer has become its mean (about zero: dark and bright pebbles).
    const double fade = 1.0 - smoothstep(0.08 * L.cell, 0.16 * L.cell, blur_along);
    if (fade <= 0.0) continue;
    const std::uint64_t ls = hash_combine(seed, L.salt);
    // The 2x2 cells nearest the point: pebbles sit in the middle half of their cell and are at most a fifth of a
    // cell wide (sigma, blur included), so the pebbles of farther cells contribute below one grey level.
    const double gx = x / L.cell - 0.5, gy = y / L.cell - 0.5;
    const auto ci = static_cast<std::int64_t>(std::floor(gx));
    const auto cj = static_cast<std::int64_t>(std::floor(gy));
    double sum = 0.0;
    for (std::int64_t j = cj; j <= cj + 1; ++j) {
      for (std::int64_t i = ci; i <= ci + 1; ++i) {
        const std::uint64_t h1 = hash3(ls, i, j);
        if (field(h1, 0) >= L.presence) continue;
        const double bx = (static_cast<double>(i) + 0.25 + 0.5 * field(h1, 1)) * L.cell;
        const double by = (static_cast<double>(j) + 0.25 + 0.5 * field(h1, 2)) * L.cell;
        const double dx = x - bx, dy = y - by;
        const std::uint64_t h2 = splitmix64(h1);
        const double s_minor = L.size_min + (L.size_max - L.size_min) * field(h2, 0);
        const double s_major = s_minor * (1.0 + (L.aspect_max - 1.0) * field(h2, 1));
        const double reach = L.rectangle ? 1.5 * s_major : 4.0 * s_major;
        if (dx * dx + dy * dy > reach * reach + 16.0 * blur_along * blur_along) continue;
        // Orientation as a unit vector on the upper half circle (no trigonometry per pebble).
        const double cp = 2.0 * field(h2, 2) - 1.0, sp = std::sqrt(1.0 - cp * cp);
        const double amp = (L.amp_min + (L.amp_max - L.amp_min) * field(h2, 3)) * ((h1 >> 63) != 0 ? 1.0 : -1.0);
        if (L.rectangle) {
          // In the rectangle's frame (u along the long side): the footprint's variance along each side.
          const double u = cp * dx + sp * dy, v = -sp * dx + cp * dy;
          const double su2 = cp * cp * fxx + 2.0 * cp * sp * fxy + sp * sp * fyy;
          const double sv2 = sp * sp * fxx - 2.0 * cp * sp * fxy + cp * cp * fyy;
          const double bu = blurred_box(u, s_major, std::sqrt(su2) + 1e-9);
          if (bu == 0.0) continue;
          sum += amp * bu * blurred_box(v, s_minor, std::sqrt(sv2) + 1e-9);
          continue;
        }
        const double a2 = s_major * s_major, b2 = s_minor * s_minor;
        // Blob covariance R diag(a2, b2) R^T, plus the footprint.
        const double sxx = a2 * cp * cp + b2 * sp * sp + fxx;
        const double sxy = (a2 - b2) * cp * sp + fxy;
        const double syy = a2 * sp * sp + b2 * cp * cp + fyy;
        const double det = sxx * syy - sxy * sxy;
        const double m2 = (syy * dx * dx - 2.0 * sxy * dx * dy + sxx * dy * dy) / det;
        if (m2 > 30.0) continue;
        // The integral is conserved: a blurred pebble is wider and fainter.
        sum += amp * std::sqrt(a2 * b2 / det) * std::exp(-0.5 * m2);
      }
    }
    albedo += contrast * fade * sum;
  }
  return std::clamp(albedo, 0.03, 1.0);
}

double Renderer::rock_albedo(const Rock& rock, const Eigen::Vector3d& p, double f) const noexcept {
  double albedo = rock.albedo;
  if (!config_.rock_texture) return albedo;
  for (const NoiseOctave& o : kRockNoise) {
    const double g = blur_gain(o.wavelength, f);
    if (g < 1e-3) continue;
    albedo += o.amplitude * g *
              value_noise3(hash_combine(rock.texture_seed, o.salt), p.x() / o.wavelength, p.y() / o.wavelength,
                           p.z() / o.wavelength);
  }
  // Angular fragments in the rock's own frame: boxes in a 3-D cell grid, whose intersections with the surface
  // are sharp-cornered patches that move rigidly with the rock (corner features for rigid-body landmarks).
  for (const RockFacets& L : kRockFacets) {
    const double fade = 1.0 - smoothstep(0.06 * L.cell, 0.12 * L.cell, f);
    if (fade <= 0.0) continue;
    const std::uint64_t ls = hash_combine(rock.texture_seed, L.salt);
    const double g[3] = {p.x() / L.cell - 0.5, p.y() / L.cell - 0.5, p.z() / L.cell - 0.5};
    const std::int64_t c[3] = {static_cast<std::int64_t>(std::floor(g[0])), static_cast<std::int64_t>(std::floor(g[1])),
                               static_cast<std::int64_t>(std::floor(g[2]))};
    double sum = 0.0;
    for (std::int64_t k = c[2]; k <= c[2] + 1; ++k) {
      const std::uint64_t lk = hash_combine(ls, static_cast<std::uint64_t>(k));
      for (std::int64_t j = c[1]; j <= c[1] + 1; ++j) {
        for (std::int64_t i = c[0]; i <= c[0] + 1; ++i) {
          const std::uint64_t h1 = hash3(lk, i, j);
          if (field(h1, 0) >= L.presence) continue;
          const std::uint64_t h2 = splitmix64(h1);
          const double centre[3] = {(static_cast<double>(i) + 0.25 + 0.5 * field(h1, 1)) * L.cell,
                                    (static_cast<double>(j) + 0.25 + 0.5 * field(h1, 2)) * L.cell,
                                    (static_cast<double>(k) + 0.25 + 0.5 * field(h2, 3)) * L.cell};
          double value = (L.amp_min + (L.amp_max - L.amp_min) * field(h1, 3)) * ((h2 >> 63) != 0 ? 1.0 : -1.0);
          for (int a = 0; a < 3 && value != 0.0; ++a) {
            const double half = L.half_min + (L.half_max - L.half_min) * field(h2, a);
            value *= blurred_box(p[a] - centre[a], half, f + 1e-9);
          }
          sum += value;
        }
      }
    }
    albedo += fade * sum;
  }
  return std::clamp(albedo, 0.03, 1.0);
}

namespace {

struct RockHit {
  double t = 0.0;
  double alpha = 0.0;
  double radiance = 0.0;
};

}  // namespace

void Renderer::render(const Eigen::Matrix3d& R_wc, const Eigen::Vector3d& p_wc, std::uint64_t noise_seed,
                      std::uint8_t* out) const {
  const std::vector<Rock>& rocks = scene_->rocks();
  // Rocks per tile: those whose bounding cone (plus a pixel) overlaps the tile's cone.
  struct Candidate {
    int rock;
    Eigen::Vector3f dir;
    float angle;
  };
  std::vector<Candidate> visible;
  const double max_range = config_.haze_end + 5.0;
  for (std::size_t k = 0; k < rocks.size(); ++k) {
    const Eigen::Vector3d c = R_wc.transpose() * (rocks[k].centre - p_wc);
    const double dist = c.norm();
    const double r = rocks[k].bounding_radius() * 1.02;
    if (dist - r > max_range) continue;
    const double angle = dist <= r ? kPi : std::asin(r / dist);
    visible.push_back({static_cast<int>(k), (c / std::max(dist, 1e-9)).cast<float>(), static_cast<float>(angle)});
  }
  std::vector<std::vector<int>> tile_rocks(tiles_.size());
  for (std::size_t ti = 0; ti < tiles_.size(); ++ti) {
    const Tile& tile = tiles_[ti];
    for (const Candidate& c : visible) {
      const float limit = c.angle + tile.radius + 0.01F;
      if (limit >= static_cast<float>(kPi) || tile.centre.dot(c.dir) >= std::cos(limit)) tile_rocks[ti].push_back(c.rock);
    }
  }

  const double sky = config_.sky_grey / config_.exposure;
  std::array<RockHit, 8> hits{};
  for (std::int32_t y = 0; y < height_; ++y) {
    Rng noise(hash3(noise_seed, y, 0x6e6f));
    // The depths of the previous two pixels, extrapolated, start Newton next to the root.
    double t_prev = 0.0, t_prev2 = 0.0;
    for (std::int32_t x = 0; x < width_; ++x) {
      const std::size_t i = static_cast<std::size_t>(y) * width_ + x;
      const std::uint64_t bits = noise.next();
      if (!valid_[i]) {
        out[i] = 0;
        continue;
      }
      const Eigen::Vector3d d = R_wc * bearing_[i].cast<double>();
      const double alpha_px = pixel_angle_[i];
      double t_ground = t_prev2 > 0.0 ? 2.0 * t_prev - t_prev2 : t_prev;
      Eigen::Vector3d n;
      double background = sky;
      double cos_g = 1.0;
      if (intersect_ground(p_wc, d, t_ground, n)) {
        t_prev2 = t_prev;
        t_prev = t_ground;
        cos_g = std::max(std::abs(d.dot(n)), 0.02);
        const Eigen::Vector3d q = p_wc + t_ground * d;
        const double f = 0.5 * alpha_px * t_ground;
        const double g = ground_albedo(q.x(), q.y(), d, f, cos_g) * shade(n);
        const double haze = smoothstep(config_.haze_start, config_.haze_end, t_ground);
        background = g + (sky - g) * haze;
      } else {
        t_ground = 1e30;
        t_prev = t_prev2 = 0.0;
      }
      // Rocks in front of the ground, with coverage from the silhouette distance and the ground contact.
      int nh = 0;
      const std::size_t ti = static_cast<std::size_t>((y / kTile) * tiles_x_ + x / kTile);
      for (const int k : tile_rocks[ti]) {
        const Rock& rock = rocks[static_cast<std::size_t>(k)];
        const Eigen::Vector3d ol = (rock.R.transpose() * (p_wc - rock.centre)).cwiseQuotient(rock.radii);
        const Eigen::Vector3d dl = (rock.R.transpose() * d).cwiseQuotient(rock.radii);
        const double A = dl.squaredNorm(), B = ol.dot(dl), C = ol.squaredNorm() - 1.0;
        const double t_closest = -B / A;
        if (t_closest <= 0.0) continue;
        const double dmin2 = std::max(C + 1.0 - B * B / A, 0.0);
        const double dmin = std::sqrt(dmin2);
        const double r_mean = std::cbrt(rock.radii.x() * rock.radii.y() * rock.radii.z());
        const double pixel_m = alpha_px * t_closest;
        double alpha = std::clamp(0.5 + (1.0 - dmin) * r_mean / pixel_m, 0.0, 1.0);
        if (alpha <= 0.0) continue;
        double t_hit;
        Eigen::Vector3d pl;
        if (dmin < 1.0) {
          t_hit = (-B - std::sqrt(B * B - A * C)) / A;
          pl = ol + t_hit * dl;
        } else {
          t_hit = t_closest;
          pl = (ol + t_closest * dl) / std::max(dmin, 1e-12);
        }
        if (t_hit <= 0.0) continue;
        if (t_ground < 1e29) alpha *= std::clamp(0.5 + (t_ground - t_hit) * cos_g / (alpha_px * t_hit), 0.0, 1.0);
        if (alpha <= 0.0) continue;
        const Eigen::Vector3d normal = (rock.R * pl.cwiseQuotient(rock.radii)).normalized();
        const Eigen::Vector3d p_local = pl.cwiseProduct(rock.radii);
        const double f = 0.5 * alpha_px * t_hit / std::max(std::abs(normal.dot(d)), 0.3);
        double rad = rock_albedo(rock, p_local, f) * (config_.flat_rocks ? 1.0 : shade(normal));
        rad += (sky - rad) * smoothstep(config_.haze_start, config_.haze_end, t_hit);
        if (nh < static_cast<int>(hits.size())) hits[static_cast<std::size_t>(nh++)] = {t_hit, alpha, rad};
      }
      double value = background;
      if (nh > 0) {
        for (int a = 1; a < nh; ++a) {  // insertion sort by depth: rarely more than two hits
          const RockHit key = hits[static_cast<std::size_t>(a)];
          int b = a - 1;
          while (b >= 0 && hits[static_cast<std::size_t>(b)].t > key.t) {
            hits[static_cast<std::size_t>(b + 1)] = hits[static_cast<std::size_t>(b)];
            --b;
          }
          hits[static_cast<std::size_t>(b + 1)] = key;
        }
        double acc = 0.0, transmit = 1.0;
        for (int h = 0; h < nh; ++h) {
          acc += transmit * hits[static_cast<std::size_t>(h)].alpha * hits[static_cast<std::size_t>(h)].radiance;
          transmit *= 1.0 - hits[static_cast<std::size_t>(h)].alpha;
        }
        value = acc + transmit * background;
      }
      double grey = value * config_.exposure;
      if (config_.pixel_noise_sigma > 0.0) {
        // Sum of four 16-bit uniforms: mean 2, variance 1/3 (near-Gaussian), scaled to the sigma.
        const double s = field(bits, 0) + field(bits, 1) + field(bits, 2) + field(bits, 3) - 2.0;
        grey += s * (config_.pixel_noise_sigma * 1.7320508075688772);
      }
      out[i] = static_cast<std::uint8_t>(std::clamp(std::floor(grey + 0.5), 0.0, 255.0));
    }
  }
}

bool Renderer::ground_point(const Eigen::Matrix3d& R_wc, const Eigen::Vector3d& p_wc, double u, double v,
                            Eigen::Vector3d& point_world) const {
  int rock = -1;
  return surface_point(R_wc, p_wc, u, v, point_world, rock) && rock < 0;
}

bool Renderer::surface_point(const Eigen::Matrix3d& R_wc, const Eigen::Vector3d& p_wc, double u, double v,
                             Eigen::Vector3d& point_world, int& rock_index) const {
  const auto xi = static_cast<std::int32_t>(std::lround(u)), yi = static_cast<std::int32_t>(std::lround(v));
  if (xi < 0 || yi < 0 || xi >= width_ || yi >= height_) return false;
  // Bilinear bearing at the sub-pixel position from the table (the lens is smooth at this scale).
  const std::int32_t x0 = std::clamp(static_cast<std::int32_t>(std::floor(u)), 0, width_ - 2);
  const std::int32_t y0 = std::clamp(static_cast<std::int32_t>(std::floor(v)), 0, height_ - 2);
  const double fx = u - x0, fy = v - y0;
  auto b = [&](std::int32_t x, std::int32_t y) { return bearing_[static_cast<std::size_t>(y) * width_ + x].cast<double>(); };
  const Eigen::Vector3d bc =
      ((1 - fx) * (1 - fy) * b(x0, y0) + fx * (1 - fy) * b(x0 + 1, y0) + (1 - fx) * fy * b(x0, y0 + 1) + fx * fy * b(x0 + 1, y0 + 1))
          .normalized();
  const Eigen::Vector3d d = R_wc * bc;
  double t = 0.0;
  Eigen::Vector3d n;
  const bool ground = intersect_ground(p_wc, d, t, n);
  double best = ground ? t : 1e30;
  rock_index = -1;
  const double pixel = pixel_angle_[static_cast<std::size_t>(yi) * width_ + xi];
  for (std::size_t k = 0; k < scene_->rocks().size(); ++k) {
    const Rock& rock = scene_->rocks()[k];
    const Eigen::Vector3d ol = (rock.R.transpose() * (p_wc - rock.centre)).cwiseQuotient(rock.radii);
    const Eigen::Vector3d dl = (rock.R.transpose() * d).cwiseQuotient(rock.radii);
    const double A = dl.squaredNorm(), B = ol.dot(dl), C = ol.squaredNorm() - 1.0;
    const double tc = -B / A;
    if (tc <= 0.0 || tc > best + rock.bounding_radius()) continue;
    const double dmin = std::sqrt(std::max(C + 1.0 - B * B / A, 0.0));
    const double margin = 3.0 * pixel * tc / rock.radii.minCoeff();
    if (std::abs(dmin - 1.0) < margin) return false;  // on a silhouette: no single surface
    if (dmin >= 1.0) continue;
    const double th = (-B - std::sqrt(B * B - A * C)) / A;
    if (th > 0.0 && th < best) {
      // Near the ground contact the two surfaces meet: no single surface either.
      if (ground && std::abs(t - th) < 3.0 * pixel * th / 0.2) return false;
      best = th;
      rock_index = static_cast<int>(k);
    }
  }
  if (best >= 1e29) return false;
  point_world = p_wc + best * d;
  return true;
}

}  // namespace cairn::sim
