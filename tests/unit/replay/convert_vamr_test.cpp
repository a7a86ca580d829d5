// cairn-convert vamr on the shared VAMR exercise-1 sequence: frames and times, K and D.txt as the recording's
// calibration (the radial-pixel lens model checked against D.txt's formula), the ground truth as the inverse of
// poses.txt, and what a bad JPEG or a bad poses line does (an error naming the file, no recording left behind).
#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <Eigen/Geometry>
#include <cmath>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "cairn/convert/converters.hpp"
#include "cairn/convert/recording_writer.hpp"
#include "cairn/test/shared_data.hpp"
#include "cairn/vision/lens_models.hpp"
#include "temp_dir.hpp"

namespace cairn::convert {
namespace {
namespace fs = std::filesystem;

std::vector<std::vector<std::string>> rows(const fs::path& file, const char* separators) {
  std::vector<std::vector<std::string>> out;
  std::ifstream in(file);
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    out.push_back(split(line, separators));
  }
  return out;
}

TEST(ConvertVamr, WritesEveryFrameItsTimeTheRadialPixelCalibrationAndThePosesInverse) {
  CAIRN_REQUIRE_SHARED_DATA(src, "vamr-cube");
  replay::test::TempDir dst;
  const fs::path rec = dst.path() / "rec";
  std::ostringstream progress;
  ConvertOptions o;
  o.progress = &progress;
  const ConvertSummary s = convert_vamr(src, rec, o);
  EXPECT_EQ(s.frames, 736u);
  EXPECT_EQ(s.poses, 736u);
  EXPECT_NE(progress.str().find("camera0: 736/736 frames"), std::string::npos) << progress.str();

  // Every frame, at index / 30 s.
  const auto frames = rows(rec / "camera0/frames.csv", ",");
  ASSERT_EQ(frames.size(), 737u);
  for (std::size_t i = 0; i < 736; ++i) {
    ASSERT_EQ(std::stoll(frames[i + 1][0]), std::llround(static_cast<double>(i) * 1e9 / 30.0)) << i;
    ASSERT_TRUE(fs::exists(rec / "camera0" / frames[i + 1][1])) << i;
  }

  // K.txt and D.txt as the calibration.
  const auto k = rows(src / "K.txt", " ");
  const auto d = rows(src / "D.txt", " ");
  const YAML::Node cam = YAML::LoadFile((rec / "recording.yaml").string())["cameras"]["camera0"];
  EXPECT_EQ(cam["image_size"][0].as<int>(), 752);
  EXPECT_EQ(cam["image_size"][1].as<int>(), 480);
  EXPECT_DOUBLE_EQ(cam["rate_hz"].as<double>(), 30.0);
  EXPECT_EQ(cam["lens"]["model"].as<std::string>(), "pinhole");
  EXPECT_EQ(cam["lens"]["distortion_model"].as<std::string>(), "radial-pixel");
  vision::LensParams p;
  p.kind = vision::LensKind::kPinholeRadialPixel;
  p.width = 752;
  p.height = 480;
  p.fx = cam["lens"]["intrinsics"][0].as<double>();
  p.fy = cam["lens"]["intrinsics"][1].as<double>();
  p.cx = cam["lens"]["intrinsics"][2].as<double>();
  p.cy = cam["lens"]["intrinsics"][3].as<double>();
  EXPECT_EQ(p.fx, std::stod(k[0][0]));
  EXPECT_EQ(p.fy, std::stod(k[1][1]));
  EXPECT_EQ(p.cx, std::stod(k[0][2]));
  EXPECT_EQ(p.cy, std::stod(k[1][2]));
  ASSERT_EQ(cam["lens"]["distortion"].size(), 2u);
  const double k1 = std::stod(d[0][0]);
  const double k2 = std::stod(d[0][1]);
  p.distortion[0] = cam["lens"]["distortion"][0].as<double>();
  p.distortion[1] = cam["lens"]["distortion"][1].as<double>();
  EXPECT_EQ(p.distortion[0], k1);
  EXPECT_EQ(p.distortion[1], k2);

  // The lens model undoes D.txt's formula p_d = (1 + k1 r² + k2 r⁴)(p − c) + c, r² in px², to 1e-6 px.
  vision::LensStorage lens;
  ASSERT_EQ(vision::make_lens(p, lens), Status::kOk);
  for (const auto& [ox, oy] : std::vector<std::pair<double, double>>{{0, 0}, {300, 200}, {-340, -240}, {120, -35},
                                                                       {-10, 230}, {390, 0}}) {
    const double r2 = ox * ox + oy * oy;
    const double f = 1.0 + k1 * r2 + k2 * r2 * r2;
    const Eigen::Vector2d distorted(p.cx + f * ox, p.cy + f * oy);
    Eigen::Vector3d bearing;
    ASSERT_EQ(lens.get()->unproject(distorted, bearing), Status::kOk) << ox << "," << oy;
    EXPECT_NEAR(p.fx * bearing.x() / bearing.z(), ox, 1e-6) << ox << "," << oy;
    EXPECT_NEAR(p.fy * bearing.y() / bearing.z(), oy, 1e-6) << ox << "," << oy;
    Eigen::Vector2d back;
    ASSERT_EQ(lens.get()->project(Eigen::Vector3d(ox / p.fx, oy / p.fy, 1.0), back), Status::kOk);
    EXPECT_NEAR((back - distorted).norm(), 0.0, 1e-9) << ox << "," << oy;
  }

  // Ground truth: T_world_body · T_body_camera = T_camera_world⁻¹ for every frame (Eigen's axis-angle).
  ASSERT_EQ(cam["T_body_camera"].size(), 16u);
  Eigen::Matrix3d r_body_camera;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) r_body_camera(r, c) = cam["T_body_camera"][4 * r + c].as<double>();
  const auto poses = rows(src / "poses.txt", " ");
  const auto gt = rows(rec / "groundtruth.tum", " ");
  ASSERT_EQ(poses.size(), 736u);
  ASSERT_EQ(gt.size(), 736u);
  double worst_p = 0.0;
  double worst_r = 0.0;
  for (std::size_t i = 0; i < 736; ++i) {
    const Eigen::Vector3d w(std::stod(poses[i][0]), std::stod(poses[i][1]), std::stod(poses[i][2]));
    const Eigen::Vector3d t(std::stod(poses[i][3]), std::stod(poses[i][4]), std::stod(poses[i][5]));
    const Eigen::Matrix3d r_cw = Eigen::AngleAxisd(w.norm(), w.normalized()).toRotationMatrix();
    EXPECT_NEAR(std::stod(gt[i][0]), static_cast<double>(i) / 30.0, 1e-9);
    const Eigen::Vector3d p_wb(std::stod(gt[i][1]), std::stod(gt[i][2]), std::stod(gt[i][3]));
    const Eigen::Quaterniond q_wb(std::stod(gt[i][7]), std::stod(gt[i][4]), std::stod(gt[i][5]), std::stod(gt[i][6]));
    const Eigen::Matrix3d r_wc = q_wb.toRotationMatrix() * r_body_camera;
    // The camera centre in the world maps to the camera origin; world axes map by R_cw.
    worst_p = std::max(worst_p, (r_cw * p_wb + t).norm());
    worst_r = std::max(worst_r, (r_cw * r_wc - Eigen::Matrix3d::Identity()).norm());
  }
  EXPECT_LT(worst_p, 1e-9);
  EXPECT_LT(worst_r, 1e-9);
  // The camera looks at the board from 0.26-0.38 m (data README): its centre is that far from z = 0.
  const double z0 = std::abs(std::stod(gt[0][3]));
  EXPECT_GT(z0, 0.2);
  EXPECT_LT(z0, 0.45);
}

// A temporary copy of the first `n` frames of the sequence that a test may spoil.
fs::path copy_source(const fs::path& src, const fs::path& dir, std::size_t n) {
  fs::create_directories(dir / "images");
  for (const char* f : {"K.txt", "D.txt"}) fs::copy_file(src / f, dir / f);
  std::ifstream in(src / "poses.txt");
  std::ofstream out(dir / "poses.txt");
  std::string line;
  for (std::size_t i = 0; i < n && std::getline(in, line); ++i) out << line << "\n";
  for (std::size_t i = 1; i <= n; ++i) {
    char name[32];
    std::snprintf(name, sizeof name, "img_%04zu.jpg", i);
    fs::copy_file(src / "images" / name, dir / "images" / name);
  }
  return dir;
}

int convert(const fs::path& src, const fs::path& dst, std::string& err_text, const char* extra = nullptr) {
  std::ostringstream out;
  std::ostringstream err;
  const std::string s = src.string();
  const std::string d = dst.string();
  std::vector<const char*> argv{"cairn-convert", "vamr", s.c_str(), d.c_str(), "--quiet"};
  if (extra != nullptr) {
    argv.push_back("--fps");
    argv.push_back(extra);
  }
  const int rc = convert_main(static_cast<int>(argv.size()), argv.data(), out, err);
  err_text = err.str();
  return rc;
}

TEST(ConvertVamr, ABadJpegOrPosesLineFailsNamingTheFileAndLeavesNoRecording) {
  CAIRN_REQUIRE_SHARED_DATA(src, "vamr-cube");
  replay::test::TempDir tmp;
  const fs::path copy = copy_source(src, tmp.path() / "src", 4);
  const fs::path rec = tmp.path() / "rec";
  std::string err;
  ASSERT_EQ(convert(copy, rec, err, "10"), 0) << err;
  ASSERT_TRUE(fs::exists(rec / "recording.yaml"));
  const auto frames = rows(rec / "camera0/frames.csv", ",");
  ASSERT_EQ(frames.size(), 5u);
  EXPECT_EQ(frames[2][0], "100000000");  // --fps 10
  const auto left_no_recording = [&] {
    EXPECT_FALSE(fs::exists(rec / "recording.yaml"));
    EXPECT_FALSE(fs::exists(rec / "camera0" / "frames.csv"));
    EXPECT_FALSE(fs::exists(rec / "camera0" / "000000.pgm"));
    EXPECT_FALSE(fs::exists(rec / "groundtruth.tum"));
  };

  // A truncated JPEG: the frame before it was written, and is removed again with everything else.
  const fs::path third = copy / "images" / "img_0003.jpg";
  const std::string good = read_text(third);
  std::ofstream(third, std::ios::binary | std::ios::trunc) << good.substr(0, good.size() / 2);
  EXPECT_EQ(convert(copy, rec, err), 1);
  EXPECT_NE(err.find("img_0003.jpg: bad JPEG"), std::string::npos) << err;
  left_no_recording();

  // Garbage bytes with a JPEG's start marker.
  std::string garbage = good;
  for (std::size_t i = 600; i < garbage.size(); i += 7) garbage[i] = static_cast<char>(i * 131u);
  std::ofstream(third, std::ios::binary | std::ios::trunc) << garbage;
  EXPECT_EQ(convert(copy, rec, err), 1);
  EXPECT_NE(err.find("img_0003.jpg: bad JPEG"), std::string::npos) << err;
  left_no_recording();
  std::ofstream(third, std::ios::binary | std::ios::trunc) << "not a jpeg at all";
  EXPECT_EQ(convert(copy, rec, err), 1);
  EXPECT_NE(err.find("img_0003.jpg: bad JPEG"), std::string::npos) << err;
  std::ofstream(third, std::ios::binary | std::ios::trunc) << good;
  ASSERT_EQ(convert(copy, rec, err), 0) << err;

  // A malformed poses line, a letter for a number, a missing line: file and line named, and nothing written
  // (the text inputs are read before the destination is touched).
  fs::remove_all(rec);
  const std::string poses = read_text(copy / "poses.txt");
  const std::size_t second = poses.find('\n') + 1;
  const std::size_t second_end = poses.find('\n', second);
  const std::string line2 = poses.substr(second, second_end - second);
  std::ofstream(copy / "poses.txt", std::ios::trunc)
      << poses.substr(0, second) << line2.substr(0, line2.rfind(' ')) << poses.substr(second_end);
  EXPECT_EQ(convert(copy, rec, err), 1);
  EXPECT_NE(err.find("poses.txt:2: expected 6 numbers (wx wy wz tx ty tz), got 5"), std::string::npos) << err;
  EXPECT_FALSE(fs::exists(rec));
  std::ofstream(copy / "poses.txt", std::ios::trunc) << poses.substr(0, second) << "x" << poses.substr(second);
  EXPECT_EQ(convert(copy, rec, err), 1);
  EXPECT_NE(err.find("poses.txt:2: expected a number"), std::string::npos) << err;
  std::ofstream(copy / "poses.txt", std::ios::trunc) << poses.substr(0, second_end + 1);
  EXPECT_EQ(convert(copy, rec, err), 1);
  EXPECT_NE(err.find("poses.txt: 2 poses for 4 images"), std::string::npos) << err;
  EXPECT_FALSE(fs::exists(rec));

  // --fps is vamr's only, and must be a positive rate.
  EXPECT_EQ(convert(copy, rec, err, "0"), 2);
  EXPECT_NE(err.find("--fps expects a positive frame rate"), std::string::npos) << err;
}

}  // namespace
}  // namespace cairn::convert
