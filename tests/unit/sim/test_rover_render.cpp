// Rendering geometry (a rock's projected centre with the shared lens model lands where the image shows it),
// determinism of whole recordings, and the recording's layout.
#include <cmath>
#include <filesystem>
#include <string>
#include <vector>

#include <Eigen/Geometry>
#include <gtest/gtest.h>

#include "cairn/sim/rover_recording.hpp"
#include "cairn/sim/rover_scene.hpp"
#include "cairn/vision/lens_models.hpp"
#include "rover_test_util.hpp"

namespace cairn::sim {
namespace {

namespace fs = std::filesystem;

// A level camera at 1 m looking along +x (camera z = world x, x = -world y, y = -world z).
Eigen::Matrix3d level_camera() {
  Eigen::Matrix3d R;
  R << 0, 0, 1,  //
      -1, 0, 0,  //
      0, -1, 0;
  return R;
}

struct Centroid {
  double u = 0.0, v = 0.0, mass = 0.0;
};

// Coverage-weighted centroid of a flat-shaded rock over a uniform ground: value = ground + a (rock - ground).
Centroid centroid(const std::vector<std::uint8_t>& img, int w, int h, double ground, double rock) {
  Centroid c;
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      const double a = (img[static_cast<std::size_t>(y * w + x)] - ground) / (rock - ground);
      if (a <= 0.002) continue;
      c.u += a * x;
      c.v += a * y;
      c.mass += a;
    }
  }
  c.u /= c.mass;
  c.v /= c.mass;
  return c;
}

void check_rock_centroids(const vision::LensParams& params, double tolerance_px) {
  vision::LensStorage lens;
  ASSERT_TRUE(ok(vision::make_lens(params, lens)));
  const Terrain flat(1, 0.0);
  RenderConfig cfg;
  cfg.ground_texture = false;
  cfg.rock_texture = false;
  cfg.flat_rocks = true;
  cfg.pixel_noise_sigma = 0.0;
  cfg.ground_albedo = 0.1;
  cfg.haze_start = 1e5;
  cfg.haze_end = 2e5;
  cfg.exposure = 200.0;
  // The sky at the ground's grey: only the rock differs from the background.
  const double ground_radiance = 0.1 * (0.35 + 0.75 * std::sin(35.0 * 3.14159265358979 / 180.0));
  cfg.sky_grey = ground_radiance * cfg.exposure;
  const Eigen::Matrix3d R_wc = level_camera();
  const Eigen::Vector3d p_wc(0.0, 0.0, 1.0);
  const double ground_grey = 0.1 * (0.35 + 0.75 * std::sin(35.0 * 3.14159265358979 / 180.0)) * 200.0;
  // Centres in the world: straight ahead below the horizon, and off to both sides and downwards.
  const std::vector<Eigen::Vector3d> centres{{7.0, 0.0, 0.55}, {6.0, 1.2, 0.35}, {5.0, -1.5, 0.2}, {8.0, 2.5, 0.6}};
  for (const Eigen::Vector3d& c : centres) {
    Rock rock;
    rock.centre = c;
    rock.radii = Eigen::Vector3d::Constant(0.15);
    rock.albedo = 1.0;
    const Scene scene(1, flat, {rock});
    const Renderer renderer(scene, *lens.get(), cfg);
    std::vector<std::uint8_t> img(static_cast<std::size_t>(params.width * params.height));
    renderer.render(R_wc, p_wc, 0, img.data());
    const Centroid m = centroid(img, params.width, params.height, std::round(ground_grey), 200.0);
    Eigen::Vector2d uv;
    ASSERT_TRUE(ok(lens.get()->project(R_wc.transpose() * (c - p_wc), uv)));
    // A sphere's silhouette centroid sits slightly outward of its centre's projection (perspective): about
    // f tan(theta) sec^2(theta) beta^2, below 0.1 px for these rocks (beta = 0.15 m / 5 m).
    EXPECT_NEAR(m.u, uv.x(), tolerance_px) << "rock at " << c.transpose();
    EXPECT_NEAR(m.v, uv.y(), tolerance_px) << "rock at " << c.transpose();
    // The silhouette's area: a disc of angular radius beta seen at f pixels per radian (pinhole, near axis).
    EXPECT_GT(m.mass, 20.0);
  }
}

TEST(RoverRender, RockCentreProjectsWhereTheImageShowsItPinhole) {
  RoverOptions o;
  check_rock_centroids(rover_lens(o), 0.25);
  // Straight ahead is the principal point, independently of the lens code.
  vision::LensStorage lens;
  ASSERT_TRUE(ok(vision::make_lens(rover_lens(o), lens)));
  Eigen::Vector2d uv;
  ASSERT_TRUE(ok(lens.get()->project(level_camera().transpose() * Eigen::Vector3d(7.0, 0.0, 0.0), uv)));
  EXPECT_NEAR(uv.x(), 319.5, 1e-9);
  EXPECT_NEAR(uv.y(), 239.5, 1e-9);
}

TEST(RoverRender, RockCentreProjectsWhereTheImageShowsItFisheye) {
  RoverOptions o;
  o.lens = "fisheye";
  const vision::LensParams p = rover_lens(o);
  EXPECT_EQ(p.kind, vision::LensKind::kKannalaBrandt);
  check_rock_centroids(p, 0.25);
}

TEST(RoverRender, RockAheadOfThePrincipalPointIsCentred) {
  // Independent of the lens model's project(): a sphere on the optical axis is centred on (cx, cy).
  RoverOptions o;
  vision::LensStorage lens;
  ASSERT_TRUE(ok(vision::make_lens(rover_lens(o), lens)));
  const Terrain flat(1, 0.0);
  RenderConfig cfg;
  cfg.ground_texture = false;
  cfg.rock_texture = false;
  cfg.flat_rocks = true;
  cfg.pixel_noise_sigma = 0.0;
  cfg.ground_albedo = 0.1;
  cfg.haze_start = 1e5;
  cfg.haze_end = 2e5;
  cfg.exposure = 200.0;
  cfg.sky_grey = 0.1 * (0.35 + 0.75 * std::sin(35.0 * 3.14159265358979 / 180.0)) * cfg.exposure;
  // Camera pitched down 20 degrees (the rover's mount), rock 4 m along its axis.
  const Eigen::Matrix3d R_wc = Eigen::AngleAxisd(20.0 * 3.14159265358979 / 180.0, Eigen::Vector3d::UnitY()) * level_camera();
  const Eigen::Vector3d p_wc(0.0, 0.0, 2.0);
  Rock rock;
  rock.centre = p_wc + 4.0 * R_wc.col(2);
  rock.radii = Eigen::Vector3d::Constant(0.2);
  rock.albedo = 1.0;
  const Scene scene(1, flat, {rock});
  const Renderer renderer(scene, *lens.get(), cfg);
  std::vector<std::uint8_t> img(640 * 480);
  renderer.render(R_wc, p_wc, 0, img.data());
  const double ground_grey = std::round(0.1 * (0.35 + 0.75 * std::sin(35.0 * 3.14159265358979 / 180.0)) * 200.0);
  const Centroid m = centroid(img, 640, 480, ground_grey, 200.0);
  EXPECT_NEAR(m.u, 319.5, 0.05);
  EXPECT_NEAR(m.v, 239.5, 0.05);
  // Area: pi (f tan(beta))^2 with sin(beta) = 0.2 / 4.
  const double beta = std::asin(0.05);
  EXPECT_NEAR(m.mass, 3.14159265358979 * std::pow(400.0 * std::tan(beta), 2), 0.02 * m.mass);
}

RoverOptions small(const fs::path& out, std::uint64_t seed, int threads) {
  RoverOptions o;
  o.out = out;
  o.seed = seed;
  o.duration = 1.5;
  o.width = 160;
  o.height = 120;
  o.threads = threads;
  return o;
}

std::vector<fs::path> files_of(const fs::path& dir) {
  std::vector<fs::path> out;
  for (const auto& e : fs::recursive_directory_iterator(dir)) {
    if (e.is_regular_file()) out.push_back(fs::relative(e.path(), dir));
  }
  std::sort(out.begin(), out.end());
  return out;
}

TEST(RoverRecording, SameSeedGivesByteIdenticalFilesWhateverTheThreadCountAndOtherSeedsDiffer) {
  const fs::path a = test::temp_dir("det-a"), b = test::temp_dir("det-b"), c = test::temp_dir("det-c");
  (void)generate_rover_recording(small(a, 5, 1));
  (void)generate_rover_recording(small(b, 5, 3));
  (void)generate_rover_recording(small(c, 6, 2));
  const auto fa = files_of(a), fb = files_of(b);
  ASSERT_EQ(fa, fb);
  for (const char* f : {"recording.yaml", "can.log", "groundtruth.tum", "rocks.csv", "route.csv", "route.yaml",
                        "camera0/frames.csv", "camera0/000000.pgm", "camera0/000022.pgm"}) {
    ASSERT_TRUE(std::find(fa.begin(), fa.end(), fs::path(f)) != fa.end()) << f;
  }
  for (const fs::path& f : fa) EXPECT_EQ(test::slurp(a / f), test::slurp(b / f)) << f;
  for (const char* f : {"can.log", "rocks.csv", "camera0/000010.pgm", "camera0/frames.csv"}) {
    EXPECT_NE(test::slurp(a / f), test::slurp(c / f)) << f;
  }
  // 1.5 s at 15 fps: frames 0..22, the timeline from 1000 s, timestamps within 1 ms of the frame grid.
  const std::string csv = test::slurp(a / "camera0/frames.csv");
  std::size_t lines = 0;
  std::size_t pos = csv.find('\n') + 1;
  while (pos < csv.size()) {
    const long long ns = std::stoll(csv.substr(pos));
    const double nominal = 1e12 + lines * 1e9 / 15.0;
    EXPECT_LE(std::abs(static_cast<double>(ns) - nominal), 1e6 + 1.0);
    ++lines;
    pos = csv.find('\n', pos) + 1;
  }
  EXPECT_EQ(lines, 23u);
  for (const fs::path& d : {a, b, c}) fs::remove_all(d);
}

TEST(RoverRecording, RecordingYamlDescribesTheRoverAndTheCamera) {
  const fs::path a = test::temp_dir("yaml");
  RoverOptions o = small(a, 2, 2);
  o.width = 640;
  o.height = 480;
  o.camera = false;
  (void)generate_rover_recording(o);
  const std::string y = test::slurp(a / "recording.yaml");
  for (const char* key : {"format: cairn-recording", "dataset: rover", "pose_of: body", "dbc: \"config/rover.dbc\"",
                          "messages: [GYRO_RATES, ACCELERATION, WHEEL_ENCODERS]", "intrinsics: [400, 400, 319.5, 239.5]",
                          "T_body_camera: [0, -0.3420201433256687, 0.9396926207859084, 0.3, -1, 0, 0, 0, 0, "
                          "-0.9396926207859084, -0.3420201433256687, 0.85, 0, 0, 0, 1]",
                          "wheel_radius: 0.15", "track_width: 0.6", "ticks_per_revolution: 4096", "seed: 2"}) {
    EXPECT_NE(y.find(key), std::string::npos) << key;
  }
  fs::remove_all(a);
}

}  // namespace
}  // namespace cairn::sim
