// Rigid-body landmark creation: spec §2.2–2.8 (paper Eqs. 9–26).
#include "cairn/estimation/rigid_body_fusion.hpp"

#include <algorithm>
#include <cmath>

namespace cairn::estimation {
namespace {

template <int N>
Eigen::Matrix<double, N, N> clamp_to_psd_impl(const Eigen::Matrix<double, N, N>& m) noexcept {
  const Eigen::Matrix<double, N, N> sym = 0.5 * (m + m.transpose());
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, N, N>> eig(sym);
  if (eig.info() != Eigen::Success) {
    return Eigen::Matrix<double, N, N>::Zero();
  }
  const Eigen::Matrix<double, N, 1> clamped = eig.eigenvalues().cwiseMax(0.0);
  Eigen::Matrix<double, N, N> out = eig.eigenvectors() * clamped.asDiagonal() * eig.eigenvectors().transpose();
  return 0.5 * (out + out.transpose());
}

// ∂a/∂p_i = 0 (spec §2.7), so P_77's q_w row and column are zero in theory; the eigen-reconstruction of the PSD
// fix leaves O(ε) there. They are set to 0, and the q_w variance to a tiny positive floor: a pure scale
// variance of q that the normalisation Jacobian removes, but that the filter's health checks require (P_ii > 0).
Matrix7d pose_covariance(const Matrix7d& p77, double scale_variance) noexcept {
  Matrix7d out = clamp_to_psd_impl<7>(p77);
  out.row(3).setZero();
  out.col(3).setZero();
  out(3, 3) = scale_variance;
  return out;
}

// J M Jᵀ for the 7×n Jacobian; the intermediate has fixed maximal size, so no heap.
Matrix7d sandwich(const BodyJacobian& j, const BodyMatrix& m, int n) noexcept {
  BodyJacobian jm(7, n);
  jm.noalias() = j.leftCols(n) * m.topLeftCorner(n, n);
  Matrix7d out;
  out.noalias() = jm * j.leftCols(n).transpose();
  return 0.5 * (out + out.transpose());
}

// M(α) = P_pp − α1 blkdiag(P^(i,i)) − α2 diag(P_pp) (Eq. 24): only the diagonal blocks change.
void residual_matrix(const BodyMatrix& p_pp, int count, double alpha1, double alpha2, BodyMatrix& out) noexcept {
  out = p_pp;
  for (int i = 0; i < count; ++i) {
    out.block<3, 3>(3 * i, 3 * i) *= (1.0 - alpha1);
    for (int k = 0; k < 3; ++k) {
      out(3 * i + k, 3 * i + k) -= alpha2 * p_pp(3 * i + k, 3 * i + k);
    }
  }
}

// ∂λ_min/∂α along the unit eigenvector v (spec §2.8, LM details): (−vᵀ blkdiag v, −vᵀ D v).
Eigen::Vector2d eigenvalue_gradient(const BodyMatrix& p_pp, int count, const Eigen::Ref<const Eigen::VectorXd>& v) {
  double block_term = 0.0;
  double diag_term = 0.0;
  for (int i = 0; i < count; ++i) {
    const Eigen::Vector3d vi = v.segment<3>(3 * i);
    block_term += vi.dot(p_pp.block<3, 3>(3 * i, 3 * i) * vi);
    for (int k = 0; k < 3; ++k) {
      diag_term += p_pp(3 * i + k, 3 * i + k) * vi[k] * vi[k];
    }
  }
  return Eigen::Vector2d(-block_term, -diag_term);
}

// Criterion 2 (Eqs. 24–26): LM on r(α) = λ_min(M(α)) from α = 0, α ≥ 0, then Cholesky-tested bisection back to
// the feasible side (λ_min of an affine family is concave, so Newton-like steps overshoot to λ_min < 0).
Status split_max_body_points(const RigidBodyFusionConfig& config, RigidBodyFusionWorkspace& ws, int count,
                             RigidBodyFusion& fusion) noexcept {
  const int n = 3 * count;
  const double scale = ws.p_pp.diagonal().head(n).maxCoeff();
  const double tol = 1e-12 * scale;
  Eigen::Vector2d alpha = Eigen::Vector2d::Zero();
  Eigen::Vector2d feasible = Eigen::Vector2d::Zero();

  residual_matrix(ws.p_pp, count, 0.0, 0.0, ws.residual);
  ws.eigen.compute(ws.residual, Eigen::ComputeEigenvectors);
  if (ws.eigen.info() != Eigen::Success) {
    return Status::kNumerical;
  }
  double lambda = ws.eigen.eigenvalues()[0];
  if (lambda < -1e-9 * scale) {
    return Status::kNumerical;  // P_pp itself is not PSD: the filter's health check must act, not us.
  }
  Eigen::Vector2d grad = eigenvalue_gradient(ws.p_pp, count, ws.eigen.eigenvectors().col(0));
  double damping = 1e-3 * grad.squaredNorm();
  int it = 0;
  for (; it < config.max_lm_iterations && std::fabs(lambda) > tol; ++it) {
    // One residual, two unknowns: (g gᵀ + μ I)⁻¹ g = g / (|g|² + μ), the minimum-norm damped step.
    const Eigen::Vector2d step = -lambda * grad / (grad.squaredNorm() + damping);
    const Eigen::Vector2d trial = (alpha + step).cwiseMax(0.0);
    residual_matrix(ws.p_pp, count, trial[0], trial[1], ws.residual);
    ws.eigen.compute(ws.residual, Eigen::ComputeEigenvectors);
    if (ws.eigen.info() != Eigen::Success) {
      return Status::kNumerical;
    }
    const double trial_lambda = ws.eigen.eigenvalues()[0];
    if (trial_lambda * trial_lambda < lambda * lambda) {
      alpha = trial;
      lambda = trial_lambda;
      grad = eigenvalue_gradient(ws.p_pp, count, ws.eigen.eigenvectors().col(0));
      damping *= 0.1;
      if (lambda >= 0.0) {
        feasible = alpha;
      }
    } else {
      damping = std::fmax(damping * 10.0, 1e-12 * grad.squaredNorm());
    }
    if ((trial - alpha).norm() == 0.0 && step.norm() <= 1e-15 * (1.0 + alpha.norm())) {
      break;
    }
  }
  fusion.iterations = it;

  // Back to the PSD side: bisection on the segment feasible → alpha with a Cholesky test.
  if (lambda < 0.0) {
    double lo = 0.0;
    double hi = 1.0;
    for (int b = 0; b < config.max_bisection_steps; ++b) {
      const double mid = 0.5 * (lo + hi);
      const Eigen::Vector2d a = feasible + mid * (alpha - feasible);
      residual_matrix(ws.p_pp, count, a[0], a[1], ws.residual);
      ws.llt.compute(ws.residual);
      if (ws.llt.info() == Eigen::Success) {
        lo = mid;
      } else {
        hi = mid;
      }
    }
    alpha = feasible + lo * (alpha - feasible);
  }
  alpha *= (1.0 - config.alpha_shrink);

  residual_matrix(ws.p_pp, count, alpha[0], alpha[1], ws.residual);
  ws.eigen.compute(ws.residual, Eigen::EigenvaluesOnly);
  if (ws.eigen.info() != Eigen::Success) {
    return Status::kNumerical;
  }
  fusion.residual_min_eigenvalue = ws.eigen.eigenvalues()[0];
  fusion.alpha1 = alpha[0];
  fusion.alpha2 = alpha[1];

  // Eq. 26 and Eq. 15 with J_Δ = −J_p: P_77 = J_p M(α) J_pᵀ.
  for (int i = 0; i < count; ++i) {
    Eigen::Matrix3d body = alpha[0] * ws.p_pp.block<3, 3>(3 * i, 3 * i);
    for (int k = 0; k < 3; ++k) {
      body(k, k) += alpha[1] * ws.p_pp(3 * i + k, 3 * i + k);
    }
    fusion.body_point_covariances[static_cast<std::size_t>(i)] = clamp_to_psd(body);
  }
  fusion.covariance = pose_covariance(sandwich(fusion.jacobian, ws.residual, n), config.quaternion_scale_variance);
  return Status::kOk;
}

// Criterion 1 (Eqs. 18–23): all of P_pp to the pose, the diagonal blocks of the unexplained rest to the points.
void split_max_pose(const RigidBodyFusionConfig& config, RigidBodyFusionWorkspace& ws, int count,
                    RigidBodyFusion& fusion) noexcept {
  const int n = 3 * count;
  const Matrix7d p77 = sandwich(fusion.jacobian, ws.p_pp, n);
  fusion.covariance = pose_covariance(p77, config.quaternion_scale_variance);
  for (int i = 0; i < count; ++i) {
    const Matrix37d g = rigid_body_point_jacobian(fusion.body_points[static_cast<std::size_t>(i)]);
    const Eigen::Matrix3d diff = ws.p_pp.block<3, 3>(3 * i, 3 * i) - g * p77 * g.transpose();  // Eqs. 19, 22, 23
    fusion.body_point_covariances[static_cast<std::size_t>(i)] = clamp_to_psd(diff);
  }
  fusion.alpha1 = 0.0;
  fusion.alpha2 = 0.0;
  fusion.residual_min_eigenvalue = 0.0;
  fusion.iterations = 0;
}

}  // namespace

Eigen::Matrix3d clamp_to_psd(const Eigen::Matrix3d& m) noexcept { return clamp_to_psd_impl<3>(m); }
Matrix7d clamp_to_psd(const Matrix7d& m) noexcept { return clamp_to_psd_impl<7>(m); }

Matrix37d rigid_body_point_jacobian(const Eigen::Vector3d& body_point) noexcept {
  Matrix37d g;
  g.leftCols<3>().setIdentity();
  g.col(3).setZero();
  g.rightCols<3>() = -2.0 * skew(body_point);
  return g;
}

namespace {
Eigen::Matrix3d inertia_tensor(std::span<const Eigen::Vector3d> centred) noexcept {
  Eigen::Matrix3d a = Eigen::Matrix3d::Zero();
  for (const Eigen::Vector3d& d : centred) {
    a += d.squaredNorm() * Eigen::Matrix3d::Identity() - d * d.transpose();
  }
  return a;
}
}  // namespace

double inertia_conditioning(std::span<const Eigen::Vector3d> centred_points) noexcept {
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(inertia_tensor(centred_points), Eigen::EigenvaluesOnly);
  const Eigen::Vector3d ev = eig.eigenvalues();
  if (eig.info() != Eigen::Success || !(ev[2] > 0.0)) {
    return 0.0;
  }
  return std::fmax(ev[0], 0.0) / ev[2];
}

Status fuse_rigid_body_gathered(std::span<const Eigen::Vector3d> points, const RigidBodyFusionConfig& config,
                                RigidBodyFusionWorkspace& ws, RigidBodyFusion& fusion) noexcept {
  const int count = static_cast<int>(points.size());
  if (count < 3 || count > kMaxBodyPoints || ws.p_pp.rows() != 3 * count || ws.p_pp.cols() != 3 * count) {
    return Status::kInvalidInput;
  }
  const int n = 3 * count;
  if (!ws.p_pp.allFinite()) {
    return Status::kInvalidInput;
  }
  // Eq. 9: centroid and centred body points; Eq. 11: the pose is a pure translation.
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const Eigen::Vector3d& p : points) {
    if (!p.allFinite()) {
      return Status::kInvalidInput;
    }
    mean += p;
  }
  mean /= count;
  fusion.count = count;
  fusion.split = config.split;
  fusion.eta_map_land.t = mean;
  fusion.eta_map_land.q = quat_identity();
  for (int i = 0; i < count; ++i) {
    fusion.body_points[static_cast<std::size_t>(i)] = points[static_cast<std::size_t>(i)] - mean;
  }
  const std::span<const Eigen::Vector3d> body(fusion.body_points.data(), static_cast<std::size_t>(count));
  const Eigen::Matrix3d a = inertia_tensor(body);
  if (!(inertia_conditioning(body) >= config.min_inertia_ratio)) {
    return Status::kNumerical;
  }
  const Eigen::Matrix3d a_inv = a.inverse();

  // J_p of Eq. 16 in closed form at q = identity, Σ Δ_i = 0 (spec §2.7): ∂t/∂p_i = I/N, ∂a/∂p_i = 0,
  // ∂(b,c,d)/∂p_i = ½ A⁻¹ [Δ_i]×.
  fusion.jacobian.setZero(7, n);
  for (int i = 0; i < count; ++i) {
    fusion.jacobian.block<3, 3>(0, 3 * i) = Eigen::Matrix3d::Identity() / count;
    fusion.jacobian.block<3, 3>(4, 3 * i) = 0.5 * a_inv * skew(fusion.body_points[static_cast<std::size_t>(i)]);
  }
  // Symmetrise once: the filter's P may carry rounding asymmetry. In place: an expression with a temporary would
  // put another 3N×3N fixed-maximum-size matrix (74 KB) on the stack (tests/unit/stack_budget).
  for (int j = 0; j < n; ++j) {
    for (int i = j + 1; i < n; ++i) {
      const double v = 0.5 * (ws.p_pp(i, j) + ws.p_pp(j, i));
      ws.p_pp(i, j) = v;
      ws.p_pp(j, i) = v;
    }
  }

  if (config.split == CovarianceSplit::kMaxPoseCovariance) {
    split_max_pose(config, ws, count, fusion);
    return Status::kOk;
  }
  if (config.split == CovarianceSplit::kMaxBodyPointCovariance) {
    return split_max_body_points(config, ws, count, fusion);
  }
  return Status::kInvalidInput;
}

Status fuse_rigid_body(std::span<const Eigen::Vector3d> points, std::span<const int> state_offsets,
                       const CovarianceView& P, const RigidBodyFusionConfig& config, RigidBodyFusionWorkspace& ws,
                       RigidBodyFusion& fusion) noexcept {
  const int count = static_cast<int>(points.size());
  if (state_offsets.size() != points.size() || count < 3 || count > kMaxBodyPoints) {
    return Status::kInvalidInput;
  }
  if (P.data == nullptr) {
    return Status::kInvalidInput;
  }
  for (const int off : state_offsets) {
    if (off < 0 || off + 3 > P.dim) {
      return Status::kOutOfRange;
    }
  }
  ws.p_pp.resize(3 * count, 3 * count);
  for (int j = 0; j < 3 * count; ++j) {
    const int cj = state_offsets[static_cast<std::size_t>(j / 3)] + j % 3;
    for (int i = 0; i < 3 * count; ++i) {
      ws.p_pp(i, j) = P(state_offsets[static_cast<std::size_t>(i / 3)] + i % 3, cj);
    }
  }
  return fuse_rigid_body_gathered(points, config, ws, fusion);
}

Status rigid_body_cross_covariance(const RigidBodyFusion& fusion, std::span<const int> state_offsets,
                                   const CovarianceView& P, MutableMatrixView cross_rows) noexcept {
  if (static_cast<int>(state_offsets.size()) != fusion.count || cross_rows.rows() != 7 || cross_rows.cols() != P.dim ||
      P.data == nullptr) {
    return Status::kInvalidInput;
  }
  for (const int off : state_offsets) {
    if (off < 0 || off + 3 > P.dim) {
      return Status::kOutOfRange;
    }
  }
  for (int c = 0; c < P.dim; ++c) {
    Vector7d acc = Vector7d::Zero();
    for (int i = 0; i < fusion.count; ++i) {
      const int off = state_offsets[static_cast<std::size_t>(i)];
      const Eigen::Vector3d p_col(P(off, c), P(off + 1, c), P(off + 2, c));
      acc.noalias() += fusion.jacobian.block<7, 3>(0, 3 * i) * p_col;
    }
    cross_rows.col(c) = acc;
  }
  return Status::kOk;
}

}  // namespace cairn::estimation
