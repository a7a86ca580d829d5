// The covariance audit: a positive semi-definite covariance passes untouched (a quaternion's zero direction and
// an exact dependency included); a defect no 2×2 minor shows is found, repaired by adding uncertainty only, and
// counted; slices walk the landmark table across frames; the Estimator counts and the repaired state passes.
#include "cairn/estimation/covariance_audit.hpp"

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <limits>
#include <random>

#include "cairn/estimation/ekf_state.hpp"
#include "cairn/estimation/landmark_table.hpp"
#include "cairn/test/covariance_checks.hpp"

namespace cairn::estimation {
namespace {

constexpr int kRobotDim = robot::kPoseDim;  // t, q

Eigen::MatrixXd random_spd(int n, std::mt19937& rng) {
  std::normal_distribution<double> d(0.0, 1.0);
  Eigen::MatrixXd a(n, n + 3);
  for (int i = 0; i < a.size(); ++i) a.data()[i] = d(rng);
  return a * a.transpose() / n + Eigen::MatrixXd::Identity(n, n) * 0.05;
}

Eigen::MatrixXd minimal_dense(const EkfState& state, const LandmarkTable& table) {
  return test::minimal_covariance(state, table, kRobotDim);
}

class CovarianceAuditTest : public ::testing::Test {
 protected:
  // A robot (t, q) and `count` landmarks of `type`, with a random SPD covariance over the whole state.
  void build(int count, LandmarkType type) {
    ASSERT_EQ(state.init(512), Status::kOk);
    table.clear();
    int n = kRobotDim;
    for (int i = 0; i < count; ++i) {
      ASSERT_NE(table.append(type, n), nullptr);
      n += landmark_dim(type);
    }
    Eigen::VectorXd x = Eigen::VectorXd::Zero(n);
    x.segment<4>(robot::kQuaternion) = Eigen::Vector4d(0.8, 0.2, -0.4, 0.4).normalized();
    for (const LandmarkEntry& e : table.entries()) {
      if (e.type == LandmarkType::kRigidBody) x.segment<4>(e.offset + 3) = Eigen::Vector4d(0.5, 0.5, 0.5, 0.5);
      if (e.type == LandmarkType::kInverseDepth) x(e.offset + inverse_depth::kInverseDistance) = 0.2;
    }
    const Eigen::MatrixXd p = random_spd(n, rng);
    ASSERT_EQ(state.reset(x.data(), view(p)), Status::kOk);
  }
  void inject_three_way_defect(int a, int b, int c) { test::inject_indefinite_triple(state, a, b, c); }
  std::mt19937 rng{11};
  EkfState state;
  LandmarkTable table;
  CovarianceAudit audit;
  CovarianceAuditConfig config{};
};

TEST_F(CovarianceAuditTest, APositiveDefiniteCovariancePassesUntouched) {
  build(10, LandmarkType::kXyz);
  const Eigen::MatrixXd before = state.covariance_dense();
  const CovarianceAuditReport r = audit.run(state, table, kRobotDim, config);
  EXPECT_EQ(r.repairs, 0);
  EXPECT_GT(r.min_pivot, 0.0);
  EXPECT_TRUE(r.sweep_done);
  EXPECT_EQ(state.covariance_dense(), before);
}

TEST_F(CovarianceAuditTest, AQuaternionsZeroDirectionAndAnExactDependencyAreNotDefects) {
  build(4, LandmarkType::kRigidBody);
  // Project every quaternion's direction out (as the normalisation Jacobian does) and make the first body's
  // position an exact copy of the robot's (as an anchor is when it is made): P is singular, and right.
  const int n = state.dim();
  Eigen::MatrixXd j = Eigen::MatrixXd::Identity(n, n);
  auto project = [&](int off) {
    const Eigen::Vector4d q = state.mean().segment<4>(off);
    j.block<4, 4>(off, off) = Eigen::Matrix4d::Identity() - q * q.transpose();
  };
  project(robot::kQuaternion);
  for (const LandmarkEntry& e : table.entries()) project(e.offset + 3);
  j.block<3, 3>(table.at(0).offset, table.at(0).offset).setZero();
  j.block<3, 3>(table.at(0).offset, robot::kPosition).setIdentity();
  const Eigen::MatrixXd p = j * state.covariance_dense() * j.transpose();
  const Eigen::VectorXd x = state.mean();
  ASSERT_EQ(state.reset(x.data(), view(p)), Status::kOk);
  const CovarianceAuditReport r = audit.run(state, table, kRobotDim, config);
  EXPECT_EQ(r.repairs, 0) << "min pivot " << r.min_pivot;
  EXPECT_GT(r.min_pivot, -config.tolerance);
}

TEST_F(CovarianceAuditTest, ADefectNoTwoByTwoMinorShowsIsFoundRepairedByAddingUncertaintyAndCounted) {
  build(6, LandmarkType::kXyz);
  inject_three_way_defect(robot::kPosition, table.at(2).offset, table.at(4).offset + 1);
  ASSERT_TRUE(state.sane());
  {
    Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(minimal_dense(state, table));
    ASSERT_LT(eig.eigenvalues().minCoeff(), -0.1) << "the injected covariance must be indefinite";
  }
  const Eigen::MatrixXd before = state.covariance_dense();
  const CovarianceAuditReport r = audit.run(state, table, kRobotDim, config);
  EXPECT_EQ(r.repairs, 1);
  EXPECT_LT(r.min_pivot, -0.1);
  // Repaired: positive semi-definite in minimal coordinates, and only uncertainty was added (P_new − P_old ⪰ 0).
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> after(minimal_dense(state, table));
  EXPECT_GE(after.eigenvalues().minCoeff(), 0.0);
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> added(state.covariance_dense() - before);
  EXPECT_GE(added.eigenvalues().minCoeff(), -1e-12);
  // The next frame finds nothing more to repair.
  EXPECT_EQ(audit.run(state, table, kRobotDim, config).repairs, 0);
}

TEST_F(CovarianceAuditTest, SlicesWalkTheTableAcrossFramesAndFindADefectWhereItIs) {
  build(40, LandmarkType::kInverseDepth);  // a slice holds the robot (6) and 7 landmarks (42): 6 slices a sweep
  config.slices_per_frame = 1;
  const LandmarkEntry& far = table.at(37);  // in the sixth slice
  inject_three_way_defect(robot::kPosition + 1, far.offset + inverse_depth::kInverseDistance, far.offset + 2);
  int frames = 0;
  int found_at = -1;
  bool swept = false;
  while (!swept && frames < 10) {
    const CovarianceAuditReport r = audit.run(state, table, kRobotDim, config);
    ++frames;
    EXPECT_EQ(r.slices, 1);
    if (r.repairs > 0) found_at = frames;
    swept = r.sweep_done;
  }
  EXPECT_EQ(frames, 6);
  EXPECT_EQ(found_at, 6);
  config.slices_per_frame = 8;
  const CovarianceAuditReport all = audit.run(state, table, kRobotDim, config);
  EXPECT_EQ(all.slices, 6);
  EXPECT_TRUE(all.sweep_done);
  EXPECT_EQ(all.repairs, 0);
}

TEST_F(CovarianceAuditTest, ANonFiniteSliceIsReportedNotRepaired) {
  build(3, LandmarkType::kXyz);
  state.set_cov(table.at(1).offset, 0, std::numeric_limits<double>::quiet_NaN());
  const CovarianceAuditReport r = audit.run(state, table, kRobotDim, config);
  EXPECT_EQ(r.not_finite, 1);
  EXPECT_EQ(r.repairs, 0);
}

TEST_F(CovarianceAuditTest, ZeroSlicesPerFrameTurnsItOff) {
  build(3, LandmarkType::kXyz);
  inject_three_way_defect(0, table.at(0).offset, table.at(1).offset);
  config.slices_per_frame = 0;
  const CovarianceAuditReport r = audit.run(state, table, kRobotDim, config);
  EXPECT_EQ(r.slices, 0);
  EXPECT_EQ(r.repairs, 0);
}

}  // namespace
}  // namespace cairn::estimation
