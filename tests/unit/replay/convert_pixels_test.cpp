// The PGM frames cairn-convert writes hold exactly the PNG's pixels, and the JPEG's luma, by OpenCV's decoder.
#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include <fstream>
#include <string>
#include <vector>

#include "cairn/convert/converters.hpp"
#include "cairn/replay/pgm.hpp"
#include "cairn/test/shared_data.hpp"
#include "temp_dir.hpp"

namespace cairn::convert {
namespace {
namespace fs = std::filesystem;

void expect_same_pixels(const fs::path& png, const fs::path& pgm, int read_flags = cv::IMREAD_UNCHANGED) {
  const cv::Mat expected = cv::imread(png.string(), read_flags);
  ASSERT_FALSE(expected.empty()) << png;
  ASSERT_EQ(expected.type(), CV_8UC1) << png;
  std::vector<std::uint8_t> px(static_cast<std::size_t>(expected.total()));
  replay::PgmInfo info;
  ASSERT_EQ(replay::read_pgm(pgm.string().c_str(), 4096, 4096, px, {}, info), Status::kOk) << pgm;
  ASSERT_EQ(info.width, expected.cols);
  ASSERT_EQ(info.height, expected.rows);
  std::size_t differing = 0;
  for (int y = 0; y < expected.rows; ++y)
    for (int x = 0; x < expected.cols; ++x)
      differing += px[static_cast<std::size_t>(y * expected.cols + x)] != expected.at<std::uint8_t>(y, x);
  EXPECT_EQ(differing, 0u) << pgm;
}

TEST(ConvertPixels, EurocFramesMatchOpenCvDecoding) {
  CAIRN_REQUIRE_SHARED_DATA(src, "euroc-v1_01-micro");
  replay::test::TempDir dst;
  ConvertOptions o;
  o.max_frames = 3;
  ASSERT_EQ(convert_euroc(src, dst.path(), o).frames, 3u);
  std::ifstream csv(src / "mav0/cam0/data.csv");
  std::string line;
  std::getline(csv, line);  // header
  for (int i = 0; i < 3; ++i) {
    std::getline(csv, line);
    const std::string name = line.substr(line.find(',') + 1);
    char pgm[16];
    std::snprintf(pgm, sizeof(pgm), "%06d.pgm", i);
    expect_same_pixels(src / "mav0/cam0/data" / name, dst.path() / "camera0" / pgm);
  }
}

TEST(ConvertPixels, KittiFramesMatchOpenCvDecoding) {
  CAIRN_REQUIRE_SHARED_DATA(src, "kitti-07-first160");
  replay::test::TempDir dst;
  ConvertOptions o;
  o.max_frames = 2;
  ASSERT_EQ(convert_kitti(src, dst.path(), o).frames, 2u);
  expect_same_pixels(src / "image_0/000000.png", dst.path() / "camera0/000000.pgm");
  expect_same_pixels(src / "image_0/000001.png", dst.path() / "camera0/000001.pgm");
}

// OpenCV decodes a 3-channel JPEG read as IMREAD_GRAYSCALE through libjpeg's JCS_GRAYSCALE output, the
// converter's path: with both on Debian's libjpeg-turbo the pixels are equal, not merely within the ±1 that
// differing IDCTs or colour conversions would give.
TEST(ConvertPixels, VamrFramesEqualOpenCvGreyDecodingOfTheJpeg) {
  CAIRN_REQUIRE_SHARED_DATA(src, "vamr-cube");
  replay::test::TempDir dst;
  ConvertOptions o;
  o.max_frames = 3;
  ASSERT_EQ(convert_vamr(src, dst.path(), o).frames, 3u);
  const cv::Mat colour = cv::imread((src / "images/img_0001.jpg").string(), cv::IMREAD_UNCHANGED);
  ASSERT_EQ(colour.channels(), 3);  // the source is a colour JPEG with grey content
  expect_same_pixels(src / "images/img_0001.jpg", dst.path() / "camera0/000000.pgm", cv::IMREAD_GRAYSCALE);
  expect_same_pixels(src / "images/img_0003.jpg", dst.path() / "camera0/000002.pgm", cv::IMREAD_GRAYSCALE);
}

}  // namespace
}  // namespace cairn::convert
