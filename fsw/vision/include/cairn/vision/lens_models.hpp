#pragma once
// The three lens models behind LensModel, and make_lens(): builds one from a LensParams into caller storage
// (a variant, no heap).
#include <variant>

#include "cairn/vision/lens_model.hpp"

namespace cairn::vision {

// Pinhole with radial-tangential distortion, OpenCV convention:
//   x = X/Z, y = Y/Z, r² = x²+y², x' = x(1+k1 r²+k2 r⁴+k3 r⁶) + 2p1xy + p2(r²+2x²), (y' likewise), u = fx x'+cx.
// The same class serves kPinholeRadialPixel, whose radius is measured in pixels of the undistorted image:
//   r² = (fx x)² + (fy y)², x' = x(1+k1 r²+k2 r⁴), no tangential terms. With fx ≠ fy no radtan coefficients give
//   this map exactly (r² would be fx²(x² + (fy/fx)² y²)), so it is its own kind (the VAMR exercise data's D.txt).
class PinholeRadTan final : public LensModel {
 public:
  explicit PinholeRadTan(const LensParams& params) noexcept;
  [[nodiscard]] static Status validate(const LensParams& params) noexcept;
  [[nodiscard]] Status project(const Eigen::Vector3d& p_c, Eigen::Vector2d& uv,
                               Jacobian23* d_uv_d_p = nullptr) const noexcept override;
  [[nodiscard]] Status unproject(const Eigen::Vector2d& uv, Eigen::Vector3d& bearing) const noexcept override;
  [[nodiscard]] const LensParams& params() const noexcept override { return params_; }

 private:
  LensParams params_;
  double weight_x_;  // r² = weight_x x² + weight_y y²: 1, 1 for radtan; fx², fy² for radii in pixels
  double weight_y_;
  double max_r2_;  // squared undistorted radius (in r²'s units) where the radial polynomial stops increasing
};

// Kannala-Brandt equidistant fisheye, OpenCV fisheye convention: θ = angle from the optical axis,
// θd = θ(1+k1θ²+k2θ⁴+k3θ⁶+k4θ⁸), (x', y') = θd (X, Y)/√(X²+Y²), u = fx x'+cx. θ = atan2(√(X²+Y²), Z) equals
// OpenCV's atan(r) in front of the camera and extends the model past 90° for wide lenses.
class KannalaBrandt final : public LensModel {
 public:
  explicit KannalaBrandt(const LensParams& params) noexcept;
  [[nodiscard]] static Status validate(const LensParams& params) noexcept;
  [[nodiscard]] Status project(const Eigen::Vector3d& p_c, Eigen::Vector2d& uv,
                               Jacobian23* d_uv_d_p = nullptr) const noexcept override;
  [[nodiscard]] Status unproject(const Eigen::Vector2d& uv, Eigen::Vector3d& bearing) const noexcept override;
  [[nodiscard]] const LensParams& params() const noexcept override { return params_; }

 private:
  LensParams params_;
  double max_theta_;  // angle from the axis where θd(θ) stops increasing, at most π
};

// Unified omnidirectional model (Mei & Rives 2007), OpenCV omnidir convention: Xs = X/|X|,
// (x, y) = (Xs, Ys)/(Zs+xi), radial-tangential (k1, k2, p1, p2), u = fx x' + s y' + cx, v = fy y' + cy.
// Valid where the projection is one-to-one: Zs > -1/xi for xi > 1, Zs > -xi otherwise.
class UnifiedOmni final : public LensModel {
 public:
  explicit UnifiedOmni(const LensParams& params) noexcept;
  [[nodiscard]] static Status validate(const LensParams& params) noexcept;
  [[nodiscard]] Status project(const Eigen::Vector3d& p_c, Eigen::Vector2d& uv,
                               Jacobian23* d_uv_d_p = nullptr) const noexcept override;
  [[nodiscard]] Status unproject(const Eigen::Vector2d& uv, Eigen::Vector3d& bearing) const noexcept override;
  [[nodiscard]] const LensParams& params() const noexcept override { return params_; }

 private:
  LensParams params_;
  double max_r2_;  // as for PinholeRadTan, on the plane of the shifted unit sphere
  double min_zs_;  // smallest Zs of the unit-sphere point for which the projection is one-to-one
};

// Storage for any one lens model, filled by make_lens().
class LensStorage {
 public:
  // The model, or nullptr before a successful make_lens().
  [[nodiscard]] const LensModel* get() const noexcept;

 private:
  friend Status make_lens(const LensParams& params, LensStorage& out) noexcept;
  std::variant<std::monostate, PinholeRadTan, KannalaBrandt, UnifiedOmni> model_;
};

// Validates `params` (finite, positive focal lengths and image size, xi >= 0) and builds the model into `out`.
// kConfig on invalid parameters; `out` is left unchanged then.
[[nodiscard]] Status make_lens(const LensParams& params, LensStorage& out) noexcept;

}  // namespace cairn::vision
