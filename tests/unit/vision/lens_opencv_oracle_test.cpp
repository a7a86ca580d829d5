// Lens models against OpenCV as the oracle: cv::projectPoints (pinhole + radial-tangential),
// cv::fisheye::projectPoints (Kannala-Brandt) and cv::omnidir::projectPoints (Mei), to 1e-6 px.
#include <random>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/calib3d.hpp>
#include <opencv2/ccalib/omnidir.hpp>

#include "cairn/vision/lens_models.hpp"
#include "lens_test_support.hpp"

namespace cairn::vision {
namespace {

constexpr int kParameterSets = 40;
constexpr int kPointsPerSet = 200;
constexpr double kTolerancePx = 1e-6;
// OpenCV's fisheye model divides by Z (atan(r) with r = |(X,Y)|/Z): it is only defined in front of the camera.
constexpr double kFisheyeOracleMaxTheta = 85.0 * 3.14159265358979 / 180.0;

std::vector<cv::Point2d> opencv_project(const LensParams& p, const std::vector<cv::Point3d>& points) {
  std::vector<cv::Point2d> out;
  const cv::Vec3d zero(0.0, 0.0, 0.0);
  const cv::Matx33d k(p.fx, p.skew, p.cx, 0.0, p.fy, p.cy, 0.0, 0.0, 1.0);
  const auto& d = p.distortion;
  switch (p.kind) {
    case LensKind::kPinholeRadTan:
      cv::projectPoints(points, zero, zero, k, cv::Vec<double, 5>(d[0], d[1], d[2], d[3], d[4]), out);
      break;
    case LensKind::kPinholeRadialPixel:
      // OpenCV has no radial model on pixel radii: its undistorted pinhole pixel, then the model's formula on the
      // pixel offset, p_d = (1 + k1 r² + k2 r⁴)(p − c) + c (the VAMR exercise's D.txt definition).
      cv::projectPoints(points, zero, zero, k, cv::noArray(), out);
      for (cv::Point2d& q : out) {
        const double dx = q.x - p.cx;
        const double dy = q.y - p.cy;
        const double r2 = dx * dx + dy * dy;
        const double s = 1.0 + d[0] * r2 + d[1] * r2 * r2;
        q = cv::Point2d(s * dx + p.cx, s * dy + p.cy);
      }
      break;
    case LensKind::kKannalaBrandt:
      cv::fisheye::projectPoints(points, out, zero, zero, k, cv::Vec4d(d[0], d[1], d[2], d[3]));
      break;
    case LensKind::kUnifiedOmni:
      cv::omnidir::projectPoints(points, out, zero, zero, k, p.xi, cv::Vec4d(d[0], d[1], d[2], d[3]));
      break;
  }
  return out;
}

void expect_agrees_with_opencv(LensKind kind, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  double worst = 0.0;
  for (int set = 0; set < kParameterSets; ++set) {
    const LensParams params = test::random_params(kind, rng);
    LensStorage storage;
    ASSERT_EQ(make_lens(params, storage), Status::kOk);
    std::vector<cv::Point3d> points;
    std::vector<Eigen::Vector2d> ours;
    for (int i = 0; i < kPointsPerSet; ++i) {
      const Eigen::Vector3d p = test::random_point(params, rng, kFisheyeOracleMaxTheta);
      Eigen::Vector2d uv;
      ASSERT_EQ(storage.get()->project(p, uv), Status::kOk);
      points.emplace_back(p.x(), p.y(), p.z());
      ours.push_back(uv);
    }
    const std::vector<cv::Point2d> theirs = opencv_project(params, points);
    ASSERT_EQ(theirs.size(), ours.size());
    for (std::size_t i = 0; i < ours.size(); ++i) {
      const double err = std::hypot(ours[i].x() - theirs[i].x, ours[i].y() - theirs[i].y);
      worst = std::max(worst, err);
      EXPECT_LT(err, kTolerancePx) << test::name_of(kind) << " set " << set << " point " << points[i];
    }
  }
  std::printf("[ oracle   ] %s: worst difference to OpenCV %.3g px over %d points\n", test::name_of(kind), worst,
              kParameterSets * kPointsPerSet);
}

TEST(LensOpenCvOracle, PinholeRadTanMatchesCvProjectPoints) { expect_agrees_with_opencv(LensKind::kPinholeRadTan, 21); }
TEST(LensOpenCvOracle, PinholeRadialPixelMatchesTheFormulaOnOpenCvPinholePixels) {
  expect_agrees_with_opencv(LensKind::kPinholeRadialPixel, 24);
}
TEST(LensOpenCvOracle, KannalaBrandtMatchesCvFisheyeProjectPoints) {
  expect_agrees_with_opencv(LensKind::kKannalaBrandt, 22);
}
TEST(LensOpenCvOracle, UnifiedOmniMatchesCvOmnidirProjectPoints) {
  expect_agrees_with_opencv(LensKind::kUnifiedOmni, 23);
}

}  // namespace
}  // namespace cairn::vision
