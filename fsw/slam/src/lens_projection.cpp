// CameraProjection adapter over vision::LensModel (see lens_projection.hpp for the choice of the ray Jacobian).
#include "cairn/slam/lens_projection.hpp"

#include <Eigen/LU>

namespace cairn::slam {
using namespace estimation;  // the filter this pipeline drives

bool LensProjection::project(const Eigen::Vector3d& p_cam, Eigen::Vector2d& z,
                             Eigen::Matrix<double, 2, 3>* jac) const noexcept {
  if (lens_ == nullptr) return false;
  vision::Jacobian23 j;
  if (!ok(lens_->project(p_cam, z, jac != nullptr ? &j : nullptr))) return false;
  if (jac != nullptr) *jac = j;
  return true;
}

bool LensProjection::unproject(const Eigen::Vector2d& z, Eigen::Vector3d& ray,
                               Eigen::Matrix<double, 3, 2>* jac) const noexcept {
  if (lens_ == nullptr || !z.allFinite()) return false;
  if (!ok(lens_->unproject(z, ray))) return false;
  if (jac != nullptr) {
    Eigen::Vector2d z_back;
    vision::Jacobian23 j;
    if (!ok(lens_->project(ray, z_back, &j))) return false;
    const Eigen::Matrix2d jjt = j * j.transpose();
    const double det = jjt.determinant();
    if (!(std::abs(det) > 1e-30) || !std::isfinite(det)) return false;
    *jac = j.transpose() * jjt.inverse();
  }
  return true;
}

}  // namespace cairn::slam
