#include "cairn/estimation/covariance_audit.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

#include <Eigen/Core>
#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>

namespace cairn::estimation {
namespace {

// A slice holds at most one quaternion per three minimal coordinates, so this many state coordinates.
constexpr int kMaxSliceStates = kAuditMaxSliceDim + kAuditMaxSliceDim / 3 + 1;
constexpr int kMaxGroups = 3 + 2 * (kAuditMaxSliceDim / 3);
constexpr int kMaxRepairPasses = 4;

using SliceMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::ColMajor, kAuditMaxSliceDim,
                                  kAuditMaxSliceDim>;
using StateMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::ColMajor, kMaxSliceStates,
                                  kMaxSliceStates>;
using MapMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::ColMajor, kAuditMaxSliceDim,
                                kMaxSliceStates>;
using SliceVector = Eigen::Matrix<double, Eigen::Dynamic, 1, Eigen::ColMajor, kAuditMaxSliceDim, 1>;

// A run of state coordinates: plain (each one a minimal coordinate) or a quaternion (four states, three errors).
struct Group {
  int offset = 0;
  int width = 0;
  bool quaternion = false;
};

struct Slice {
  std::array<Group, kMaxGroups> groups{};
  int count = 0;
  int minimal = 0;
  int states = 0;

  void add(int offset, int width, bool quaternion) noexcept {
    if (width <= 0) return;
    groups[static_cast<std::size_t>(count++)] = {offset, width, quaternion};
    minimal += quaternion ? 3 : width;
    states += width;
  }
};

[[nodiscard]] int minimal_dim(LandmarkType type) noexcept {
  return type == LandmarkType::kRigidBody ? 6 : landmark_dim(type);
}

void add_landmark(Slice& s, const LandmarkEntry& e) noexcept {
  if (e.type == LandmarkType::kRigidBody) {
    s.add(e.offset + rigid_body::kPosition, 3, false);
    s.add(e.offset + rigid_body::kQuaternion, 4, true);
  } else {
    s.add(e.offset, e.dim(), false);
  }
}

// δθ = 2 Ξ(q)ᵀ δq for a Hamilton quaternion (w, x, y, z): the attitude error of a quaternion perturbation.
Eigen::Matrix<double, 3, 4> attitude_map(const double* q) noexcept {
  const double w = q[0], x = q[1], y = q[2], z = q[3];
  Eigen::Matrix<double, 3, 4> g;
  g << -x, w, z, -y,  //
      -y, -z, w, x,   //
      -z, y, -x, w;
  return 2.0 * g;
}

// M = T P Tᵀ: the slice's covariance in minimal coordinates. T is the identity but for each quaternion's 3 × 4
// attitude map, so it is applied group by group: O(m·k) instead of two dense products.
SliceMatrix minimal_covariance(const EkfState& state, const Slice& s) noexcept {
  std::array<int, kMaxSliceStates> index{};
  int k = 0;
  for (int g = 0; g < s.count; ++g) {
    const Group& grp = s.groups[static_cast<std::size_t>(g)];
    for (int i = 0; i < grp.width; ++i) index[static_cast<std::size_t>(k++)] = grp.offset + i;
  }
  StateMatrix p(k, k);
  for (int j = 0; j < k; ++j) {
    for (int i = 0; i < k; ++i) p(i, j) = state.cov(index[static_cast<std::size_t>(i)], index[static_cast<std::size_t>(j)]);
  }
  MapMatrix tp(s.minimal, k);  // T P
  SliceMatrix m(s.minimal, s.minimal);
  int row = 0;
  int col = 0;
  for (int g = 0; g < s.count; ++g) {
    const Group& grp = s.groups[static_cast<std::size_t>(g)];
    if (grp.quaternion) {
      tp.middleRows(row, 3).noalias() = attitude_map(state.mean_data() + grp.offset).lazyProduct(p.middleRows(col, 4));
      row += 3;
    } else {
      tp.middleRows(row, grp.width) = p.middleRows(col, grp.width);
      row += grp.width;
    }
    col += grp.width;
  }
  row = 0;
  col = 0;
  for (int g = 0; g < s.count; ++g) {
    const Group& grp = s.groups[static_cast<std::size_t>(g)];
    if (grp.quaternion) {
      m.middleCols(row, 3).noalias() =
          tp.middleCols(col, 4).lazyProduct(attitude_map(state.mean_data() + grp.offset).transpose());
      row += 3;
    } else {
      m.middleCols(row, grp.width) = tp.middleCols(col, grp.width);
      row += grp.width;
    }
    col += grp.width;
  }
  return m;
}

// The smallest pivot of the LDLᵀ (diagonal pivoting) of the correlation matrix of m: by Sylvester's law of inertia
// it has as many negative pivots as the matrix has negative eigenvalues, and a zero pivot for a structural
// dependency (an inverse-depth anchor is a copy of the camera position when it is made). Fills `corr` with the
// correlation matrix and `scale` with the variances used to form it.
double smallest_pivot(const SliceMatrix& m, SliceMatrix& corr, SliceVector& scale) noexcept {
  const int n = static_cast<int>(m.rows());
  scale.resize(n);
  for (int i = 0; i < n; ++i) scale(i) = m(i, i) > 0.0 ? m(i, i) : 1.0;
  corr.resize(n, n);
  for (int j = 0; j < n; ++j) {
    for (int i = 0; i < n; ++i) corr(i, j) = m(i, j) / std::sqrt(scale(i) * scale(j));
  }
  const Eigen::LDLT<SliceMatrix> ldlt(corr);
  if (ldlt.info() == Eigen::Success) return ldlt.vectorD().minCoeff();
  // Eigen's LDLᵀ gives up on a valid pivot after an exact zero one (a coordinate known exactly, such as the
  // robot's at the start of a run): then the eigenvalues decide.
  const Eigen::SelfAdjointEigenSolver<SliceMatrix> eig(corr, Eigen::EigenvaluesOnly);
  return eig.info() == Eigen::Success ? eig.eigenvalues().minCoeff() : -std::numeric_limits<double>::infinity();
}

// Adds δ·scale_r to every variance r of the slice (a quaternion: σ²/4 (I − q qᵀ) with σ² = δ · its largest scale).
void inflate(EkfState& state, const Slice& s, const SliceVector& scale, double delta) noexcept {
  int row = 0;
  for (int g = 0; g < s.count; ++g) {
    const Group& grp = s.groups[static_cast<std::size_t>(g)];
    if (grp.quaternion) {
      const double sigma2 = delta * scale.segment<3>(row).maxCoeff();
      Eigen::Vector4d q = Eigen::Map<const Eigen::Vector4d>(state.mean_data() + grp.offset);
      q /= q.norm();
      const Eigen::Matrix4d add = 0.25 * sigma2 * (Eigen::Matrix4d::Identity() - q * q.transpose());
      for (int j = 0; j < 4; ++j) {
        for (int i = j; i < 4; ++i) {
          state.set_cov(grp.offset + i, grp.offset + j, state.cov(grp.offset + i, grp.offset + j) + add(i, j));
        }
      }
      row += 3;
    } else {
      for (int i = 0; i < grp.width; ++i) {
        const int idx = grp.offset + i;
        state.set_cov(idx, idx, state.cov(idx, idx) + delta * scale(row + i));
      }
      row += grp.width;
    }
  }
}

// Checks one slice; repairs it if it is not positive definite. Counts into `report`.
void audit_slice(EkfState& state, const Slice& s, double tolerance, CovarianceAuditReport& report) noexcept {
  ++report.slices;
  SliceMatrix corr;
  SliceVector scale;
  bool repaired = false;
  for (int pass = 0; pass < kMaxRepairPasses; ++pass) {
    const SliceMatrix m = minimal_covariance(state, s);
    if (!m.allFinite()) {
      ++report.not_finite;
      return;
    }
    const double pivot = smallest_pivot(m, corr, scale);
    if (pass == 0) report.min_pivot = std::min(report.min_pivot, pivot);
    if (pivot >= -tolerance) break;
    // The smallest isotropic inflation that lifts every eigenvalue of the correlation matrix to `tolerance`.
    const Eigen::SelfAdjointEigenSolver<SliceMatrix> eig(corr, Eigen::EigenvaluesOnly);
    const double lambda_min = eig.info() == Eigen::Success ? eig.eigenvalues().minCoeff() : pivot;
    inflate(state, s, scale, tolerance - std::min(lambda_min, 0.0));
    repaired = true;
  }
  if (repaired) ++report.repairs;
}

}  // namespace

CovarianceAuditReport CovarianceAudit::run(EkfState& state, const LandmarkTable& table, int robot_dim,
                                           const CovarianceAuditConfig& config) noexcept {
  CovarianceAuditReport report;
  const int n = table.size();
  if (config.slices_per_frame <= 0 || robot_dim < robot::kPoseDim || robot_dim - 1 > kAuditMaxSliceDim) {
    return report;
  }
  if (cursor_ >= n) cursor_ = 0;
  for (int k = 0; k < config.slices_per_frame; ++k) {
    Slice s;
    s.add(robot::kPosition, 3, false);
    s.add(robot::kQuaternion, 4, true);
    s.add(robot::kPoseDim, robot_dim - robot::kPoseDim, false);
    while (cursor_ < n && s.minimal + minimal_dim(table.at(cursor_).type) <= kAuditMaxSliceDim) {
      add_landmark(s, table.at(cursor_));
      ++cursor_;
    }
    audit_slice(state, s, config.tolerance, report);
    if (cursor_ >= n) {
      cursor_ = 0;
      report.sweep_done = true;
      break;
    }
  }
  return report;
}

}  // namespace cairn::estimation
