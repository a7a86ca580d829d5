#pragma once
// Camera projection behind an interface, so that the filters know no lens: fsw/slam's LensProjection puts any
// vision::LensModel behind it. The pinhole below gives the paper's normalised projection (Eq. 37, z = (x/z, y/z))
// with f = 1, c = 0, or pixel coordinates with a focal length and principal point (Eq. 33 with §9.1's principal
// point).
#include <Eigen/Core>

namespace cairn::estimation {

class CameraProjection {
 public:
  virtual ~CameraProjection() = default;
  // z = π(p_cam) and, if jac is given, ∂z/∂p_cam. False if the point is not in front of the camera.
  [[nodiscard]] virtual bool project(const Eigen::Vector3d& p_cam, Eigen::Vector2d& z,
                                     Eigen::Matrix<double, 2, 3>* jac) const noexcept = 0;
  // A ray (not necessarily unit) through measurement z in camera coordinates and ∂ray/∂z.
  [[nodiscard]] virtual bool unproject(const Eigen::Vector2d& z, Eigen::Vector3d& ray,
                                       Eigen::Matrix<double, 3, 2>* jac) const noexcept = 0;
};

struct PinholeParameters {
  double fx = 1.0;
  double fy = 1.0;
  double cx = 0.0;
  double cy = 0.0;
  double min_depth = 1e-6;  // points closer than this (or behind) do not project
};

class PinholeProjection final : public CameraProjection {
 public:
  explicit PinholeProjection(const PinholeParameters& p = {}) noexcept : p_(p) {}
  [[nodiscard]] bool project(const Eigen::Vector3d& p_cam, Eigen::Vector2d& z,
                             Eigen::Matrix<double, 2, 3>* jac) const noexcept override {
    if (!(p_cam.z() > p_.min_depth)) return false;
    const double iz = 1.0 / p_cam.z();
    z << p_.fx * p_cam.x() * iz + p_.cx, p_.fy * p_cam.y() * iz + p_.cy;
    if (jac != nullptr) {
      // ∂proj/∂p (spec §1.8) scaled by the focal lengths.
      *jac << p_.fx * iz, 0.0, -p_.fx * p_cam.x() * iz * iz,  //
          0.0, p_.fy * iz, -p_.fy * p_cam.y() * iz * iz;
    }
    return true;
  }
  [[nodiscard]] bool unproject(const Eigen::Vector2d& z, Eigen::Vector3d& ray,
                               Eigen::Matrix<double, 3, 2>* jac) const noexcept override {
    ray << (z.x() - p_.cx) / p_.fx, (z.y() - p_.cy) / p_.fy, 1.0;
    if (jac != nullptr) *jac << 1.0 / p_.fx, 0.0, 0.0, 1.0 / p_.fy, 0.0, 0.0;
    return true;
  }
  [[nodiscard]] const PinholeParameters& parameters() const noexcept { return p_; }

 private:
  PinholeParameters p_;
};

}  // namespace cairn::estimation
