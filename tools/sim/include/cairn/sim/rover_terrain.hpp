#pragma once
// The Mars-yard ground: a gentle undulation z = h(x, y), the sum of a few plane waves drawn from the seed.
// Shared by the trajectory (the rover's attitude follows the terrain normal) and the renderer.
#include <array>
#include <cmath>
#include <cstdint>

#include <Eigen/Core>

namespace cairn::sim {

// sin and cos by range reduction and Taylor polynomials (|error| < 1e-11): the terrain is evaluated a dozen
// times per pixel, libm's sincos dominated the render time, and an explicit polynomial is also the same on
// every machine (libm picks FMA or non-FMA code paths by CPU).
inline void fast_sincos(double x, double& s, double& c) noexcept {
  constexpr double kTwoPi = 6.283185307179586, kInvTwoPi = 0.15915494309189535, kHalfPi = 1.5707963267948966;
  const double turns = x * kInvTwoPi;  // nearest integer by truncation (libm's nearbyint is an out-of-line call)
  const double whole = static_cast<double>(static_cast<std::int64_t>(turns + (turns >= 0.0 ? 0.5 : -0.5)));
  double r = x - kTwoPi * whole;  // [-pi, pi]
  // Fold into [-pi/2, pi/2]: sin(pi - r) = sin r, cos(pi - r) = -cos r.
  double sign_c = 1.0;
  if (r > kHalfPi) {
    r = 3.141592653589793 - r;
    sign_c = -1.0;
  } else if (r < -kHalfPi) {
    r = -3.141592653589793 - r;
    sign_c = -1.0;
  }
  const double r2 = r * r;
  s = r * (1.0 + r2 * (-1.0 / 6 + r2 * (1.0 / 120 + r2 * (-1.0 / 5040 + r2 * (1.0 / 362880 + r2 * (-1.0 / 39916800 +
                  r2 * (1.0 / 6227020800.0 + r2 * (-1.0 / 1307674368000.0))))))));
  c = sign_c * (1.0 + r2 * (-0.5 + r2 * (1.0 / 24 + r2 * (-1.0 / 720 + r2 * (1.0 / 40320 + r2 * (-1.0 / 3628800 +
                r2 * (1.0 / 479001600.0 + r2 * (-1.0 / 87178291200.0))))))));
}

class Terrain {
 public:
  static constexpr int kWaves = 4;

  // `amplitude` bounds |h| (metres): the wave amplitudes sum to it.
  Terrain(std::uint64_t seed, double amplitude);

  [[nodiscard]] double height(double x, double y) const noexcept {
    double h = 0.0, s = 0.0, c = 0.0;
    for (const Wave& w : waves_) {
      fast_sincos(w.kx * x + w.ky * y + w.phase, s, c);
      h += w.a * s;
    }
    return h;
  }
  // Height and its gradient (dh/dx, dh/dy) at once.
  [[nodiscard]] double height_gradient(double x, double y, double& gx, double& gy) const noexcept {
    double h = 0.0;
    gx = 0.0;
    gy = 0.0;
    for (const Wave& w : waves_) {
      double s = 0.0, c = 0.0;
      fast_sincos(w.kx * x + w.ky * y + w.phase, s, c);
      h += w.a * s;
      gx += w.a * w.kx * c;
      gy += w.a * w.ky * c;
    }
    return h;
  }
  // Unit upward normal.
  [[nodiscard]] Eigen::Vector3d normal(double x, double y) const noexcept {
    double gx = 0.0, gy = 0.0;
    (void)height_gradient(x, y, gx, gy);
    return Eigen::Vector3d(-gx, -gy, 1.0).normalized();
  }
  [[nodiscard]] double amplitude() const noexcept { return amplitude_; }

 private:
  struct Wave {
    double a = 0.0, kx = 0.0, ky = 0.0, phase = 0.0;
  };
  std::array<Wave, kWaves> waves_{};
  double amplitude_ = 0.0;
};

}  // namespace cairn::sim
