// The estimator's front end on rendered default frames: fsw/vision's FeatureExtractor finds enough corners, and
// matched corners between consecutive frames are consistent with the true motion (ground truth + the lens):
// the texture is stable, not flickering. Frames are rendered in the test from the same world as the generator.
#include <cmath>
#include <cstdio>
#include <memory>
#include <vector>

#include <gtest/gtest.h>

#include "cairn/sim/rover_recording.hpp"
#include "cairn/sim/rover_random.hpp"
#include "cairn/vision/feature_extractor.hpp"
#include "cairn/vision/lens_models.hpp"
#include "cairn/vision/matching.hpp"

namespace cairn::sim {
namespace {

struct Result {
  int frames = 0;
  int min_features = 1 << 30;
  double mean_features = 0.0;
  int ground_matches = 0;
  int consistent = 0;
  double median_error = 0.0;
  int ground_features = 0;  // frame-k features on the ground that project into frame k+1
  int redetected = 0;       // ... with a frame-(k+1) feature within 1.5 px of the true position
  int rock_matches = 0;     // matches whose frame-k feature lies on a rock
  int rock_consistent = 0;  // ... and whose frame-(k+1) feature is within 2 px of that rock point's projection
};

Result run(const RoverOptions& o, const std::vector<double>& times) {
  const RoverWorld world(o);
  vision::LensStorage lens;
  EXPECT_TRUE(ok(vision::make_lens(rover_lens(o), lens)));
  const Renderer renderer(world.scene(), *lens.get(), o.render);
  vision::FeatureExtractor extractor;
  vision::ExtractorConfig cfg;
  cfg.max_width = o.width;
  cfg.max_height = o.height;
  EXPECT_TRUE(ok(extractor.init(cfg)));
  auto prev = std::make_unique<vision::FeatureFrame>();
  auto cur = std::make_unique<vision::FeatureFrame>();
  std::vector<std::uint8_t> img(static_cast<std::size_t>(o.width * o.height));
  std::vector<vision::Match> matches(vision::kMaxFeatures);
  std::vector<double> errors;
  Result r;
  Eigen::Matrix3d R_prev;
  Eigen::Vector3d p_prev;
  for (std::size_t k = 0; k < times.size(); ++k) {
    Eigen::Matrix3d R_wc;
    Eigen::Vector3d p_wc;
    world.camera_pose(times[k], R_wc, p_wc);
    renderer.render(R_wc, p_wc, hash3(o.seed, static_cast<std::int64_t>(k), 0xf4a3e), img.data());
    const hal::ImageView view{img.data(), o.width, o.height, o.width};
    EXPECT_TRUE(ok(extractor.extract(view, *cur)));
    ++r.frames;
    r.min_features = std::min(r.min_features, cur->count);
    r.mean_features += cur->count;
    if (k > 0) {
      // Detection repeatability, independent of descriptors: the true position of each ground feature of the
      // previous frame, and whether this frame has a feature there.
      for (std::int32_t i = 0; i < prev->count; ++i) {
        const vision::Feature& a = prev->features[static_cast<std::size_t>(i)];
        Eigen::Vector3d X;
        Eigen::Vector2d uv;
        if (!renderer.ground_point(R_prev, p_prev, a.x, a.y, X)) continue;
        if (!ok(lens.get()->project(R_wc.transpose() * (X - p_wc), uv)) || !lens.get()->in_image(uv, 20.0)) continue;
        ++r.ground_features;
        for (std::int32_t j = 0; j < cur->count; ++j) {
          const vision::Feature& b = cur->features[static_cast<std::size_t>(j)];
          if (std::hypot(uv.x() - b.x, uv.y() - b.y) < 1.5) {
            ++r.redetected;
            break;
          }
        }
      }
      vision::MatchConfig mc;
      mc.mutual = true;
      const std::int32_t n = vision::match_brute_force({prev->descriptors.data(), static_cast<std::size_t>(prev->count)},
                                                       {cur->descriptors.data(), static_cast<std::size_t>(cur->count)}, mc,
                                                       matches);
      for (std::int32_t m = 0; m < n; ++m) {
        const vision::Feature& a = prev->features[static_cast<std::size_t>(matches[static_cast<std::size_t>(m)].query)];
        const vision::Feature& b = cur->features[static_cast<std::size_t>(matches[static_cast<std::size_t>(m)].train)];
        Eigen::Vector3d X;
        int rock = -1;
        if (!renderer.surface_point(R_prev, p_prev, a.x, a.y, X, rock)) continue;  // sky or a silhouette
        Eigen::Vector2d uv;
        if (!ok(lens.get()->project(R_wc.transpose() * (X - p_wc), uv))) continue;
        const double e = std::hypot(uv.x() - b.x, uv.y() - b.y);
        if (rock >= 0) {  // rocks are static rigid bodies: their texture points follow the camera motion too
          ++r.rock_matches;
          if (e < 2.0) ++r.rock_consistent;
          continue;
        }
        errors.push_back(e);
        ++r.ground_matches;
        if (e < 2.0) ++r.consistent;
      }
    }
    std::swap(prev, cur);
    R_prev = R_wc;
    p_prev = p_wc;
  }
  r.mean_features /= r.frames;
  if (!errors.empty()) {
    std::nth_element(errors.begin(), errors.begin() + errors.size() / 2, errors.end());
    r.median_error = errors[errors.size() / 2];
  }
  return r;
}

void report(const char* what, const Result& r) {
  std::printf("%s: %d frames, features min %d mean %.0f; re-detected within 1.5 px %.1f%% of %d; ground matches %d, "
              "consistent (< 2 px) %.1f%%, median reprojection %.2f px; rock matches %d, consistent %.1f%%\n",
              what, r.frames, r.min_features, r.mean_features, 100.0 * r.redetected / std::max(1, r.ground_features),
              r.ground_features, r.ground_matches, 100.0 * r.consistent / std::max(1, r.ground_matches), r.median_error,
              r.rock_matches, 100.0 * r.rock_consistent / std::max(1, r.rock_matches));
}

// Consecutive 15-fps frames on the straight, in the 180-degree arc and in the point turn of the default route.
TEST(RoverFeatures, DefaultFramesGiveManyRepeatableCorners) {
  RoverOptions o;
  o.seed = 1;
  std::vector<double> times;
  for (double start : {20.0, 60.0, 108.0}) {
    for (int k = 0; k < 4; ++k) times.push_back(start + k / 15.0);
  }
  // Each group of four is its own sequence: break the pairs between groups by rendering them separately.
  Result total;
  for (std::size_t g = 0; g < 3; ++g) {
    const Result r = run(o, {times.begin() + 4 * g, times.begin() + 4 * g + 4});
    report(g == 0 ? "straight" : g == 1 ? "arc" : "point turn", r);
    EXPECT_GE(r.min_features, 150);
    EXPECT_GT(r.ground_matches, 150);
    // Measured (seed 1): 84-89% of the matches within 2 px of the truth, median 0.25-0.36 px; corners found
    // again within 1.5 px: 63-72% (the 500-feature budget re-ranks a dense texture from frame to frame).
    EXPECT_GT(static_cast<double>(r.consistent) / r.ground_matches, 0.8);
    EXPECT_LT(r.median_error, 0.5);
    EXPECT_GT(static_cast<double>(r.redetected) / r.ground_features, 0.55);
  }
}

// Approaching a 0.56-m rock (seed 1, rock 369, from 3.3 m to 2.4 m, 1.1 m to the right): corners on its
// texture are matched from frame to frame and move with it as a rigid body.
TEST(RoverFeatures, RockTextureGivesRigidCorners) {
  RoverOptions o;
  o.seed = 1;
  std::vector<double> times;
  for (int k = 0; k < 6; ++k) times.push_back(11.0 + k / 15.0);
  const Result r = run(o, times);
  report("near a rock", r);
  EXPECT_GE(r.rock_matches, 20);
  EXPECT_GT(static_cast<double>(r.rock_consistent) / std::max(1, r.rock_matches), 0.8);
}

// Every 10 s of the default drive (straights, arcs, the stop, the point turn): never fewer than 150 features.
TEST(RoverFeatures, EnoughFeaturesAllAlongTheDefaultDrive) {
  RoverOptions o;
  o.seed = 1;
  const RoverWorld world(o);
  vision::LensStorage lens;
  ASSERT_TRUE(ok(vision::make_lens(rover_lens(o), lens)));
  const Renderer renderer(world.scene(), *lens.get(), o.render);
  vision::FeatureExtractor extractor;
  vision::ExtractorConfig cfg;
  cfg.max_width = o.width;
  cfg.max_height = o.height;
  ASSERT_TRUE(ok(extractor.init(cfg)));
  auto frame = std::make_unique<vision::FeatureFrame>();
  std::vector<std::uint8_t> img(static_cast<std::size_t>(o.width * o.height));
  int fewest = 1 << 30;
  for (double t = 0.0; t < world.trajectory().duration(); t += 10.0) {
    Eigen::Matrix3d R_wc;
    Eigen::Vector3d p_wc;
    world.camera_pose(t, R_wc, p_wc);
    renderer.render(R_wc, p_wc, 1, img.data());
    ASSERT_TRUE(ok(extractor.extract(hal::ImageView{img.data(), o.width, o.height, o.width}, *frame)));
    EXPECT_GE(frame->count, 150) << "t = " << t;
    fewest = std::min(fewest, frame->count);
  }
  std::printf("fewest features over the drive: %d (of at most %d)\n", fewest, cfg.max_features);
}

}  // namespace
}  // namespace cairn::sim
