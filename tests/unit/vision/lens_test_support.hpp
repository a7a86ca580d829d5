#pragma once
// Random lens parameters and points inside each model's valid field of view, shared by the lens tests.
#include <cmath>
#include <numbers>
#include <random>

#include <Eigen/Core>

#include "cairn/vision/lens_models.hpp"

namespace cairn::vision::test {

inline double uniform(std::mt19937_64& rng, double lo, double hi) {
  return std::uniform_real_distribution<double>(lo, hi)(rng);
}

// Parameter ranges of real lenses of each kind, kept where the distortion is one-to-one over the sampled field.
inline LensParams random_params(LensKind kind, std::mt19937_64& rng) {
  LensParams p;
  p.kind = kind;
  p.width = 752;
  p.height = 480;
  p.cx = uniform(rng, 350.0, 400.0);
  p.cy = uniform(rng, 220.0, 260.0);
  switch (kind) {
    case LensKind::kPinholeRadTan:
      p.fx = uniform(rng, 300.0, 800.0);
      p.fy = p.fx * uniform(rng, 0.98, 1.02);
      p.distortion = {uniform(rng, -0.3, 0.05), uniform(rng, 0.0, 0.1), uniform(rng, -1e-3, 1e-3),
                      uniform(rng, -1e-3, 1e-3), uniform(rng, -5e-3, 5e-3)};
      break;
    case LensKind::kPinholeRadialPixel: {
      // The normalised-coordinate ranges of the radtan case, expressed on pixel radii (k1 px⁻², k2 px⁻⁴).
      p.fx = uniform(rng, 300.0, 800.0);
      p.fy = p.fx * uniform(rng, 0.98, 1.02);
      const double f2 = p.fx * p.fx;
      p.distortion = {uniform(rng, -0.3, 0.05) / f2, uniform(rng, 0.0, 0.1) / (f2 * f2), 0.0, 0.0, 0.0};
      break;
    }
    case LensKind::kKannalaBrandt:
      p.fx = uniform(rng, 150.0, 400.0);
      p.fy = p.fx * uniform(rng, 0.98, 1.02);
      p.distortion = {uniform(rng, -0.03, 0.03), uniform(rng, -5e-3, 5e-3), uniform(rng, -2e-4, 2e-4),
                      uniform(rng, -2e-4, 2e-4), 0.0};
      break;
    case LensKind::kUnifiedOmni:
      p.fx = uniform(rng, 200.0, 900.0);
      p.fy = p.fx * uniform(rng, 0.98, 1.02);
      p.skew = uniform(rng, -1.0, 1.0);
      p.xi = uniform(rng, 0.5, 1.8);
      p.distortion = {uniform(rng, -0.3, 0.05), uniform(rng, 0.0, 0.1), uniform(rng, -1e-3, 1e-3),
                      uniform(rng, -1e-3, 1e-3), 0.0};
      break;
  }
  return p;
}

// A point at 0.5..20 m whose direction lies in the field of view the ranges above are valid for:
// normalised radius <= 1 for the pinhole and the shifted sphere, up to `max_theta` off axis for the fisheye.
inline Eigen::Vector3d random_point(const LensParams& p, std::mt19937_64& rng, double fisheye_max_theta) {
  for (;;) {
    const double theta = std::acos(uniform(rng, std::cos(std::min(fisheye_max_theta, 2.0)), 1.0));
    const double phi = uniform(rng, -std::numbers::pi, std::numbers::pi);
    const Eigen::Vector3d dir(std::sin(theta) * std::cos(phi), std::sin(theta) * std::sin(phi), std::cos(theta));
    bool inside = false;
    switch (p.kind) {
      case LensKind::kPinholeRadTan:
      case LensKind::kPinholeRadialPixel: inside = dir.z() > 0.0 && std::tan(theta) <= 1.0; break;
      case LensKind::kKannalaBrandt: inside = theta <= fisheye_max_theta; break;
      case LensKind::kUnifiedOmni: {
        const double min_zs = p.xi > 1.0 ? -1.0 / p.xi : -p.xi;
        inside = dir.z() > min_zs + 0.05 && std::sin(theta) / (dir.z() + p.xi) <= 1.0;
        break;
      }
    }
    if (inside) return dir * uniform(rng, 0.5, 20.0);
  }
}

inline const char* name_of(LensKind kind) {
  switch (kind) {
    case LensKind::kPinholeRadTan: return "pinhole-radtan";
    case LensKind::kPinholeRadialPixel: return "pinhole-radial-pixel";
    case LensKind::kKannalaBrandt: return "kannala-brandt";
    case LensKind::kUnifiedOmni: return "unified-omni";
  }
  return "?";
}

}  // namespace cairn::vision::test
