#pragma once
// Lens models: the map between a 3-D point in the camera frame (z forward, x right, y down) and a pixel.
// One interface, three implementations (pinhole + radial-tangential, Kannala-Brandt fisheye, Mei unified
// omnidirectional), so the estimator's measurement model never knows which lens it is looking through.
#include <array>
#include <cstdint>

#include <Eigen/Core>

#include "cairn/core/status.hpp"

namespace cairn::vision {

enum class LensKind : std::uint8_t {
  kPinholeRadTan,  // OpenCV cv::projectPoints, EuRoC "pinhole" + "radial-tangential"
  kKannalaBrandt,  // OpenCV cv::fisheye (equidistant), Kannala & Brandt 2006
  kUnifiedOmni,    // OpenCV cv::omnidir (Mei & Rives 2007): unit sphere, shift by xi, then radial-tangential
  kPinholeRadialPixel,  // pinhole, radial terms on pixel offsets from the principal point (r² in px²)
};

// Plain calibration record; the application's YAML loader fills it. `distortion` meaning by kind:
//   kPinholeRadTan: k1, k2, p1, p2, k3     (OpenCV order)
//   kKannalaBrandt: k1, k2, k3, k4, unused (OpenCV fisheye order)
//   kUnifiedOmni:   k1, k2, p1, p2, unused (OpenCV omnidir order)
//   kPinholeRadialPixel: k1 [1/px²], k2 [1/px⁴], unused... (p_d − c = (1 + k1 r² + k2 r⁴)(p − c), r = |p − c| px)
struct LensParams {
  LensKind kind = LensKind::kPinholeRadTan;
  std::int32_t width = 0;   // image size in pixels; in_image() and the valid field of view use it
  std::int32_t height = 0;
  double fx = 0.0;
  double fy = 0.0;
  double cx = 0.0;
  double cy = 0.0;
  double skew = 0.0;  // K(0,1); only the omnidirectional model uses it (OpenCV omnidir's "s")
  double xi = 0.0;    // mirror parameter of the unified model
  std::array<double, 5> distortion{};
};

using Jacobian23 = Eigen::Matrix<double, 2, 3>;

class LensModel {
 public:
  virtual ~LensModel() = default;

  // Pixel of `p_c` and, when `d_uv_d_p` is not null, its 2x3 Jacobian with respect to p_c.
  // kOutOfRange when the point is outside the model's valid field of view (behind a pinhole camera, or where
  // the unified model folds), kInvalidInput for a non-finite point.
  [[nodiscard]] virtual Status project(const Eigen::Vector3d& p_c, Eigen::Vector2d& uv,
                                       Jacobian23* d_uv_d_p = nullptr) const noexcept = 0;

  // Unit bearing of pixel `uv` by a bounded iteration (at most kMaxUnprojectIterations steps).
  // kNumerical when it does not converge, kOutOfRange when the pixel has no preimage in the model.
  [[nodiscard]] virtual Status unproject(const Eigen::Vector2d& uv, Eigen::Vector3d& bearing) const noexcept = 0;

  [[nodiscard]] virtual const LensParams& params() const noexcept = 0;
  [[nodiscard]] LensKind kind() const noexcept { return params().kind; }

  [[nodiscard]] bool in_image(const Eigen::Vector2d& uv, double margin = 0.0) const noexcept {
    const LensParams& p = params();
    return uv.x() >= margin && uv.y() >= margin && uv.x() <= p.width - 1 - margin && uv.y() <= p.height - 1 - margin;
  }

  static constexpr int kMaxUnprojectIterations = 20;
};

}  // namespace cairn::vision
