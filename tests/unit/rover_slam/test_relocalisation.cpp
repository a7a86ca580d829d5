// Relocaliser (relocalisation.hpp): whole-frame descriptor matching and P3P RANSAC on a synthetic map seen from a
// known camera pose, with clutter, wrong-place matches and nothing to match; repeatable and heap-free.
#include "cairn/slam/relocalisation.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <vector>

#include "cairn/core/splitmix64.hpp"
#include "cairn/test/alloc_guard.hpp"

namespace cairn::slam {
using namespace estimation;
namespace {

vision::Descriptor256 random_descriptor(core::SplitMix64& rng) {
  vision::Descriptor256 d;
  for (auto& w : d.words) w = rng.next();
  return d;
}

// The descriptor seen again, with `flips` bits changed (viewpoint, noise).
vision::Descriptor256 seen_again(vision::Descriptor256 d, core::SplitMix64& rng, int flips) {
  for (int k = 0; k < flips; ++k) {
    const auto bit = rng.below(256);
    d.words[bit / 64] ^= 1ULL << (bit % 64);
  }
  return d;
}

struct Scene {
  std::vector<RelocalisationPoint> points;
  std::unique_ptr<vision::FeatureFrame> frame = std::make_unique<vision::FeatureFrame>();
  PointQuaternion eta_cam_map;  // the truth
  int misplaced_first = 0;      // features of points [misplaced_first, misplaced_end) sit at a wrong pixel
  int misplaced_end = 0;
};

PinholeProjection camera() { return PinholeProjection(PinholeParameters{400.0, 400.0, 319.5, 239.5}); }

// `seen` map points in view (2-12 m ahead), `misplaced` of them with their feature at a random pixel, `clutter`
// features of nothing, `unseen` map points that are not in the image at all.
Scene make_scene(int seen, int misplaced, int clutter, int unseen, std::uint64_t seed) {
  Scene s;
  core::SplitMix64 rng{seed};
  // The camera: 30° of yaw, and somewhere in the map.
  s.eta_cam_map.q = quat_exp(Eigen::Vector3d(0.05, 0.52, -0.03));
  s.eta_cam_map.t = Eigen::Vector3d(0.4, -0.2, 1.5);
  const PinholeProjection cam = camera();
  const PointQuaternion map_cam = s.eta_cam_map.inverse();
  int nf = 0;
  for (int i = 0; i < seen + unseen; ++i) {
    Eigen::Vector3d p_cam;
    if (i < seen) {
      const double z = 2.0 + 10.0 * rng.uniform();
      p_cam = Eigen::Vector3d((rng.uniform() - 0.5) * 1.5 * z, (rng.uniform() - 0.5) * 1.1 * z, z);
    } else {
      p_cam = Eigen::Vector3d(rng.uniform() - 0.5, rng.uniform() - 0.5, -3.0);  // behind the camera
    }
    RelocalisationPoint pt;
    pt.p_map = map_cam.transop(p_cam);
    pt.covariance = Eigen::Matrix3d::Identity() * 1e-4;
    pt.descriptor = random_descriptor(rng);
    pt.id = static_cast<LandmarkId>(i + 1);
    s.points.push_back(pt);
    if (i >= seen) continue;
    Eigen::Vector2d z = Eigen::Vector2d::Zero();
    EXPECT_TRUE(cam.project(p_cam, z, nullptr));
    if (i < misplaced) z = Eigen::Vector2d(640.0 * rng.uniform(), 480.0 * rng.uniform());
    vision::Feature& f = s.frame->features[static_cast<std::size_t>(nf)];
    f.x = static_cast<float>(z.x() + 0.3 * (rng.uniform() - 0.5));
    f.y = static_cast<float>(z.y() + 0.3 * (rng.uniform() - 0.5));
    s.frame->descriptors[static_cast<std::size_t>(nf)] = seen_again(pt.descriptor, rng, 10);
    ++nf;
  }
  for (int c = 0; c < clutter; ++c) {
    vision::Feature& f = s.frame->features[static_cast<std::size_t>(nf)];
    f.x = static_cast<float>(640.0 * rng.uniform());
    f.y = static_cast<float>(480.0 * rng.uniform());
    s.frame->descriptors[static_cast<std::size_t>(nf)] = random_descriptor(rng);
    ++nf;
  }
  s.frame->count = nf;
  s.misplaced_first = 0;
  s.misplaced_end = misplaced;
  return s;
}

double angle_deg(const Eigen::Vector4d& a, const Eigen::Vector4d& b) {
  const Eigen::Vector4d d = quat_multiply(a, quat_inverse(b));
  return 2.0 * std::atan2(d.tail<3>().norm(), std::abs(d[0])) * 180.0 / M_PI;
}

TEST(Relocaliser, FindsTheCameraPoseAmongClutterAndMisplacedMatches) {
  const Scene s = make_scene(/*seen=*/80, /*misplaced=*/20, /*clutter=*/150, /*unseen=*/40, 7);
  auto reloc = std::make_unique<Relocaliser>();
  core::SplitMix64 rng{1};
  RelocalisationResult r;
  ASSERT_EQ(reloc->relocalise(s.points, *s.frame, {}, camera(), RelocalisationConfig{}, rng, r), Status::kOk);
  std::printf("matches %d, inliers %d, hypotheses %d\n", r.matches, r.inliers, r.hypotheses);
  ASSERT_TRUE(r.found);
  // Every point in view matches its feature (10 of 256 bits flipped; random descriptors differ by ~128).
  EXPECT_EQ(r.matches, 80);
  EXPECT_GE(r.inliers, 58);  // the 60 well-placed ones, less any that project within 4 px of a misplaced pixel
  EXPECT_LE(r.inliers, 62);
  EXPECT_LT((r.eta_cam_map.t - s.eta_cam_map.t).norm(), 0.05);
  EXPECT_LT(angle_deg(r.eta_cam_map.q, s.eta_cam_map.q), 0.3);
  EXPECT_LT(r.hypotheses, RelocalisationConfig{}.max_hypotheses);  // 75 % inliers: the adaptive stop ends it early
  int misplaced_inliers = 0;
  for (const RelocalisationMatch& m : reloc->matches()) {
    const int i = m.point;
    if (i >= s.misplaced_first && i < s.misplaced_end && m.inlier) ++misplaced_inliers;
  }
  EXPECT_LE(misplaced_inliers, 2);
}

TEST(Relocaliser, IsRepeatableWithTheSameSeedAndRespectsUsedFeatures) {
  const Scene s = make_scene(60, 10, 100, 0, 11);
  auto reloc = std::make_unique<Relocaliser>();
  RelocalisationResult a;
  RelocalisationResult b;
  core::SplitMix64 rng_a{5};
  core::SplitMix64 rng_b{5};
  ASSERT_EQ(reloc->relocalise(s.points, *s.frame, {}, camera(), {}, rng_a, a), Status::kOk);
  ASSERT_EQ(reloc->relocalise(s.points, *s.frame, {}, camera(), {}, rng_b, b), Status::kOk);
  ASSERT_TRUE(a.found);
  EXPECT_EQ(a.eta_cam_map.t, b.eta_cam_map.t);
  EXPECT_EQ(a.eta_cam_map.q, b.eta_cam_map.q);
  EXPECT_EQ(a.inliers, b.inliers);
  // Features already used (by tracking, or non-finite) are never matched: with all but 8 used, nothing is found.
  bool used[vision::kMaxFeatures] = {};
  for (int f = 8; f < s.frame->count; ++f) used[f] = true;
  RelocalisationResult c;
  ASSERT_EQ(reloc->relocalise(s.points, *s.frame, std::span<const bool>(used, static_cast<std::size_t>(s.frame->count)),
                              camera(), {}, rng_a, c),
            Status::kOk);
  EXPECT_LE(c.matches, 8);
  EXPECT_FALSE(c.found);
  for (const RelocalisationMatch& m : reloc->matches()) EXPECT_LT(m.feature, 8);
}

TEST(Relocaliser, FewPointsOrNoMatchingDescriptorsAreNotALocation) {
  auto reloc = std::make_unique<Relocaliser>();
  core::SplitMix64 rng{3};
  RelocalisationResult r;
  // 10 true matches: fewer than min_inliers (12).
  const Scene few = make_scene(10, 0, 100, 0, 21);
  ASSERT_EQ(reloc->relocalise(few.points, *few.frame, {}, camera(), {}, rng, r), Status::kOk);
  EXPECT_EQ(r.matches, 10);
  EXPECT_FALSE(r.found);
  // A map that is not this place: its descriptors match nothing in the frame.
  Scene other = make_scene(0, 0, 300, 0, 22);
  const Scene map = make_scene(80, 0, 0, 0, 23);
  ASSERT_EQ(reloc->relocalise(map.points, *other.frame, {}, camera(), {}, rng, r), Status::kOk);
  EXPECT_LE(r.matches, 2);
  EXPECT_FALSE(r.found);
  EXPECT_EQ(r.inliers, 0);
}

TEST(Relocaliser, RejectsBadInputAndConfiguration) {
  auto reloc = std::make_unique<Relocaliser>();
  core::SplitMix64 rng{3};
  RelocalisationResult r;
  const Scene s = make_scene(20, 0, 0, 0, 31);
  RelocalisationConfig bad;
  bad.min_inliers = 3;
  EXPECT_EQ(reloc->relocalise(s.points, *s.frame, {}, camera(), bad, rng, r), Status::kInvalidInput);
  bad = RelocalisationConfig{};
  bad.ratio = 0.0F;
  EXPECT_EQ(reloc->relocalise(s.points, *s.frame, {}, camera(), bad, rng, r), Status::kInvalidInput);
  bad = RelocalisationConfig{};
  bad.confidence = 1.0;
  EXPECT_FALSE(valid_relocalisation_config(bad));
  EXPECT_TRUE(valid_relocalisation_config(RelocalisationConfig{}));
  std::vector<RelocalisationPoint> too_many(static_cast<std::size_t>(Relocaliser::kMaxMapPoints + 1));
  EXPECT_EQ(reloc->relocalise(too_many, *s.frame, {}, camera(), {}, rng, r), Status::kInvalidInput);
  auto frame = std::make_unique<vision::FeatureFrame>();
  frame->count = vision::kMaxFeatures + 1;
  EXPECT_EQ(reloc->relocalise(s.points, *frame, {}, camera(), {}, rng, r), Status::kInvalidInput);
  EXPECT_FALSE(r.found);
}

TEST(Relocaliser, TouchesNoHeap) {
  ASSERT_TRUE(test::alloc_guard_active());
  const Scene s = make_scene(200, 40, 300, 100, 41);
  auto reloc = std::make_unique<Relocaliser>();
  core::SplitMix64 rng{9};
  RelocalisationResult r;
  const PinholeProjection cam = camera();
  for (int k = 0; k < 20; ++k) {
    EXPECT_NO_HEAP((void)reloc->relocalise(s.points, *s.frame, {}, cam, {}, rng, r));
  }
  EXPECT_TRUE(r.found);
}

}  // namespace
}  // namespace cairn::slam
