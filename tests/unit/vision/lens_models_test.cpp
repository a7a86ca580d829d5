// Lens models: round trips, analytic Jacobians against finite differences, the valid field of view and the
// factory. The OpenCV comparison lives in lens_opencv_oracle_test.cpp.
#include <cmath>
#include <random>
#include <string>

#include <gtest/gtest.h>

#include "cairn/vision/lens_models.hpp"
#include "lens_test_support.hpp"

namespace cairn::vision {
namespace {

using test::name_of;
using test::random_params;
using test::random_point;

constexpr LensKind kAllKinds[] = {LensKind::kPinholeRadTan, LensKind::kKannalaBrandt, LensKind::kUnifiedOmni,
                                  LensKind::kPinholeRadialPixel};
constexpr int kParameterSets = 30;
constexpr int kPointsPerSet = 60;
constexpr double kFisheyeMaxTheta = 1.75;  // 100°: Kannala-Brandt is used beyond a hemisphere

const LensModel& build(const LensParams& p, LensStorage& storage) {
  EXPECT_EQ(make_lens(p, storage), Status::kOk);
  return *storage.get();
}

TEST(LensModels, UnprojectThenProjectReturnsThePixelTo1e9Px) {
  std::mt19937_64 rng(11);
  for (LensKind kind : kAllKinds) {
    for (int set = 0; set < kParameterSets; ++set) {
      LensStorage storage;
      const LensModel& lens = build(random_params(kind, rng), storage);
      for (int i = 0; i < kPointsPerSet; ++i) {
        const Eigen::Vector3d p = random_point(lens.params(), rng, kFisheyeMaxTheta);
        Eigen::Vector2d uv;
        ASSERT_EQ(lens.project(p, uv), Status::kOk) << name_of(kind);
        Eigen::Vector3d bearing;
        ASSERT_EQ(lens.unproject(uv, bearing), Status::kOk) << name_of(kind) << " uv " << uv.transpose();
        Eigen::Vector2d uv_again;
        ASSERT_EQ(lens.project(bearing, uv_again), Status::kOk) << name_of(kind);
        EXPECT_LT((uv_again - uv).norm(), 1e-9) << name_of(kind) << " set " << set;
        EXPECT_NEAR(bearing.norm(), 1.0, 1e-12);
        EXPECT_LT((bearing - p.normalized()).norm(), 1e-10) << name_of(kind);
      }
    }
  }
}

TEST(LensModels, AnalyticJacobianMatchesCentralDifferences) {
  std::mt19937_64 rng(12);
  for (LensKind kind : kAllKinds) {
    double worst = 0.0;
    for (int set = 0; set < kParameterSets; ++set) {
      LensStorage storage;
      const LensModel& lens = build(random_params(kind, rng), storage);
      for (int i = 0; i < kPointsPerSet; ++i) {
        const Eigen::Vector3d p = random_point(lens.params(), rng, kFisheyeMaxTheta);
        Eigen::Vector2d uv;
        Jacobian23 analytic;
        ASSERT_EQ(lens.project(p, uv, &analytic), Status::kOk);
        Jacobian23 numeric;
        const double h = 1e-5 * p.norm();
        for (int c = 0; c < 3; ++c) {
          Eigen::Vector3d plus = p;
          Eigen::Vector3d minus = p;
          plus(c) += h;
          minus(c) -= h;
          Eigen::Vector2d uv_plus;
          Eigen::Vector2d uv_minus;
          ASSERT_EQ(lens.project(plus, uv_plus), Status::kOk);
          ASSERT_EQ(lens.project(minus, uv_minus), Status::kOk);
          numeric.col(c) = (uv_plus - uv_minus) / (2.0 * h);
        }
        const double relative = (analytic - numeric).norm() / analytic.norm();
        worst = std::max(worst, relative);
        EXPECT_LT(relative, 1e-6) << name_of(kind) << " at " << p.transpose();
      }
    }
    RecordProperty(std::string("worst_relative_jacobian_error_") + name_of(kind), std::to_string(worst));
  }
}

TEST(LensModels, JacobianOnTheOpticalAxisIsThePinholeJacobian) {
  std::mt19937_64 rng(13);
  for (LensKind kind : kAllKinds) {
    LensStorage storage;
    const LensModel& lens = build(random_params(kind, rng), storage);
    const Eigen::Vector3d on_axis(0.0, 0.0, 2.0);
    Eigen::Vector2d uv;
    Jacobian23 j;
    ASSERT_EQ(lens.project(on_axis, uv, &j), Status::kOk);
    EXPECT_NEAR(uv.x(), lens.params().cx, 1e-12);
    EXPECT_NEAR(uv.y(), lens.params().cy, 1e-12);
    // Every model is a pinhole to first order at the principal point; the unified model scales by 1/(1+xi).
    const double scale = kind == LensKind::kUnifiedOmni ? 1.0 / (1.0 + lens.params().xi) : 1.0;
    EXPECT_NEAR(j(0, 0), scale * lens.params().fx / 2.0, 1e-9) << name_of(kind);
    EXPECT_NEAR(j(1, 1), scale * lens.params().fy / 2.0, 1e-9) << name_of(kind);
    EXPECT_NEAR(j(0, 2), 0.0, 1e-9);
  }
}

TEST(LensModels, PointsOutsideTheValidFieldAreRejected) {
  LensStorage storage;
  std::mt19937_64 rng(14);
  LensParams p = random_params(LensKind::kPinholeRadTan, rng);
  ASSERT_EQ(make_lens(p, storage), Status::kOk);
  Eigen::Vector2d uv;
  EXPECT_EQ(storage.get()->project(Eigen::Vector3d(0.1, 0.0, -1.0), uv), Status::kOutOfRange);
  EXPECT_EQ(storage.get()->project(Eigen::Vector3d(1.0, 0.0, 0.0), uv), Status::kOutOfRange);
  EXPECT_EQ(storage.get()->project(Eigen::Vector3d(NAN, 0.0, 1.0), uv), Status::kInvalidInput);

  p.kind = LensKind::kUnifiedOmni;
  p.xi = 0.8;
  p.distortion = {};
  ASSERT_EQ(make_lens(p, storage), Status::kOk);
  // Zs = -0.9 < -xi: the shifted projection is no longer one-to-one there.
  EXPECT_EQ(storage.get()->project(Eigen::Vector3d(0.436, 0.0, -0.9), uv), Status::kOutOfRange);
  EXPECT_EQ(storage.get()->project(Eigen::Vector3d(0.9, 0.0, -0.436), uv), Status::kOk);

  p.kind = LensKind::kKannalaBrandt;
  p.distortion = {};
  ASSERT_EQ(make_lens(p, storage), Status::kOk);
  EXPECT_EQ(storage.get()->project(Eigen::Vector3d(0.0, 0.0, -1.0), uv), Status::kOutOfRange);
  EXPECT_EQ(storage.get()->project(Eigen::Vector3d(1.0, 0.0, -0.2), uv), Status::kOk);  // 101° off axis
}

TEST(LensModels, EurocCam0UnprojectsEveryPixelOfItsImage) {
  // EuRoC V1_01 cam0 calibration (mav0/cam0/sensor.yaml): strong barrel distortion, k1 = -0.283.
  LensParams p;
  p.kind = LensKind::kPinholeRadTan;
  p.width = 752;
  p.height = 480;
  p.fx = 458.654;
  p.fy = 457.296;
  p.cx = 367.215;
  p.cy = 248.375;
  p.distortion = {-0.28340811, 0.07395907, 0.00019359, 1.76187114e-05, 0.0};
  LensStorage storage;
  ASSERT_EQ(make_lens(p, storage), Status::kOk);
  const LensModel& lens = *storage.get();
  double worst = 0.0;
  for (int v = 0; v < p.height; v += 8) {
    for (int u = 0; u < p.width; u += 8) {
      const Eigen::Vector2d uv(u, v);
      Eigen::Vector3d bearing;
      ASSERT_EQ(lens.unproject(uv, bearing), Status::kOk) << uv.transpose();
      Eigen::Vector2d back;
      ASSERT_EQ(lens.project(bearing, back), Status::kOk);
      worst = std::max(worst, (back - uv).norm());
    }
  }
  EXPECT_LT(worst, 1e-9);
}

TEST(LensModels, FactoryRejectsInvalidParametersAndKeepsThePreviousModel) {
  LensParams good;
  good.kind = LensKind::kKannalaBrandt;
  good.width = 640;
  good.height = 480;
  good.fx = good.fy = 300.0;
  good.cx = 320.0;
  good.cy = 240.0;
  LensStorage storage;
  EXPECT_EQ(storage.get(), nullptr);
  ASSERT_EQ(make_lens(good, storage), Status::kOk);
  ASSERT_NE(storage.get(), nullptr);
  EXPECT_EQ(storage.get()->kind(), LensKind::kKannalaBrandt);

  LensParams bad = good;
  bad.fx = -1.0;
  EXPECT_EQ(make_lens(bad, storage), Status::kConfig);
  bad = good;
  bad.distortion[2] = NAN;
  EXPECT_EQ(make_lens(bad, storage), Status::kConfig);
  bad = good;
  bad.width = 0;
  EXPECT_EQ(make_lens(bad, storage), Status::kConfig);
  bad = good;
  bad.kind = LensKind::kUnifiedOmni;
  bad.xi = -0.1;
  EXPECT_EQ(make_lens(bad, storage), Status::kConfig);
  EXPECT_EQ(storage.get()->kind(), LensKind::kKannalaBrandt);
}

TEST(LensModels, UnprojectOfNonFinitePixelIsInvalidInput) {
  std::mt19937_64 rng(15);
  for (LensKind kind : kAllKinds) {
    LensStorage storage;
    const LensModel& lens = build(random_params(kind, rng), storage);
    Eigen::Vector3d bearing;
    EXPECT_EQ(lens.unproject(Eigen::Vector2d(NAN, 3.0), bearing), Status::kInvalidInput) << name_of(kind);
  }
}

}  // namespace
}  // namespace cairn::vision
