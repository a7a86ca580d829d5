#pragma once
// CameraProjection over any vision::LensModel, so that the estimator's measurement models (Eqs. 56–58) work in
// the pixels of a pinhole, fisheye or omnidirectional lens. The ray Jacobian of unproject() is the minimum-norm
// right inverse of the projection Jacobian at the bearing, J⁺ = Jᵀ (J Jᵀ)⁻¹: every consumer (inverse-depth
// initialisation, normalised coordinates of the virtual observation) is invariant to the ray's scale, and J⁺ is
// exactly the inverse of π restricted to the plane orthogonal to the ray.
#include <Eigen/Core>

#include "cairn/estimation/camera_projection.hpp"
#include "cairn/vision/lens_model.hpp"

namespace cairn::slam {

class LensProjection final : public estimation::CameraProjection {
 public:
  LensProjection() noexcept = default;
  explicit LensProjection(const vision::LensModel* lens) noexcept : lens_(lens) {}
  void set_lens(const vision::LensModel* lens) noexcept { lens_ = lens; }
  [[nodiscard]] const vision::LensModel* lens() const noexcept { return lens_; }

  [[nodiscard]] bool project(const Eigen::Vector3d& p_cam, Eigen::Vector2d& z,
                             Eigen::Matrix<double, 2, 3>* jac) const noexcept override;
  [[nodiscard]] bool unproject(const Eigen::Vector2d& z, Eigen::Vector3d& ray,
                               Eigen::Matrix<double, 3, 2>* jac) const noexcept override;

 private:
  const vision::LensModel* lens_ = nullptr;
};

}  // namespace cairn::slam
