// The whole front end gives the same FeatureFrame, byte for byte, with every kernel table (simd.hpp) as with the
// scalar reference, on synthetic frames of awkward sizes and strides; and touches no heap with any table.
#include <memory>
#include <vector>

#include <gtest/gtest.h>

#include "cairn/test/alloc_guard.hpp"
#include "cairn/vision/feature_extractor.hpp"
#include "feature_frame_bytes.hpp"
#include "synthetic_images.hpp"

namespace cairn::vision {
namespace {

// `img` copied into rows `stride` bytes apart (the padding filled with a value no pixel near it has).
std::vector<std::uint8_t> with_stride(const test::Image& img, std::int32_t stride) {
  std::vector<std::uint8_t> out(static_cast<std::size_t>(stride) * static_cast<std::size_t>(img.height), 7);
  for (std::int32_t y = 0; y < img.height; ++y) {
    for (std::int32_t x = 0; x < img.width; ++x) out[static_cast<std::size_t>(y * stride + x)] = img.at(x, y);
  }
  return out;
}

struct Frame {
  const char* what;
  test::Image image;
  std::int32_t stride;
};

std::vector<Frame> synthetic_frames() {
  std::vector<Frame> frames;
  frames.push_back({"mondrian 752x480", test::render_mondrian(752, 480, 400, 5), 752});
  frames.push_back({"texture 641x479 (odd), stride 704", test::render_texture(641, 479, 6), 704});
  frames.push_back({"mondrian 333x250", test::render_mondrian(333, 250, 150, 7), 333});
  frames.push_back({"rotated texture 400x300", test::rotate(test::render_texture(400, 300, 8), 0.3, 200, 150), 400});
  test::Image saturated = test::render_mondrian(301, 203, 200, 9);
  for (auto& p : saturated.pixels) p = p < 128 ? 0 : 255;  // every difference 0 or 255
  frames.push_back({"binary mondrian 301x203", saturated, 301});
  frames.push_back({"mondrian 1280x720", test::render_mondrian(1280, 720, 900, 10), 1280});
  return frames;
}

TEST(FeatureExtractorSimd, EveryKernelTableGivesTheScalarFeatureFrameByteForByte) {
  const auto tables = simd::available_kernels();
  if (tables.size() < 2) GTEST_SKIP() << "this build has no vector kernel table (only the scalar reference)";
  auto expected = std::make_unique<FeatureFrame>();
  auto got = std::make_unique<FeatureFrame>();
  for (const Frame& f : synthetic_frames()) {
    ExtractorConfig cfg;
    cfg.max_width = f.image.width;
    cfg.max_height = f.image.height;
    cfg.levels = f.image.height < 400 ? 3 : 4;  // the top level must hold a feature inside the border
    const std::vector<std::uint8_t> pixels = with_stride(f.image, f.stride);
    const hal::ImageView view{pixels.data(), f.image.width, f.image.height, f.stride};
    FeatureExtractor reference;
    ASSERT_EQ(reference.init(cfg, simd::scalar_kernels()), Status::kOk);
    ASSERT_EQ(reference.extract(view, *expected), Status::kOk) << f.what;
    EXPECT_GT(expected->count, 100) << f.what << ": too few features for the comparison to mean something";
    for (const simd::Kernels* k : tables.subspan(1)) {
      FeatureExtractor fx;
      ASSERT_EQ(fx.init(cfg, *k), Status::kOk);
      ASSERT_EQ(fx.extract(view, *got), Status::kOk) << f.what;
      EXPECT_EQ(got->count, expected->count) << f.what << " with " << simd_isa_name(k->isa);
      EXPECT_TRUE(test::frame_bytes(*got) == test::frame_bytes(*expected))
          << f.what << " with " << simd_isa_name(k->isa) << ": first difference at feature "
          << test::first_difference(*got, *expected);
      EXPECT_EQ(fx.counters().harris_rejected, reference.counters().harris_rejected) << f.what;
    }
  }
}

TEST(FeatureExtractorSimd, TheConfigChoosesTheScalarOrTheWidestTable) {
  ExtractorConfig cfg;
  FeatureExtractor fx;
  cfg.simd = SimdMode::kScalar;
  ASSERT_EQ(fx.init(cfg), Status::kOk);
  EXPECT_EQ(fx.kernels().isa, SimdIsa::kScalar);
  cfg.simd = SimdMode::kAuto;
  ASSERT_EQ(fx.init(cfg), Status::kOk);
  EXPECT_EQ(&fx.kernels(), simd::available_kernels().back());
}

TEST(FeatureExtractorSimd, TheSse2ModeRunsTheSse2TableAndGivesTheScalarFeatureFrame) {
  if (!simd::has_table(SimdMode::kSse2)) GTEST_SKIP() << "this build has no SSE2 table (x86-64 only)";
  const test::Image image = test::render_mondrian(640, 480, 400, 11);
  const hal::ImageView view{image.pixels.data(), image.width, image.height, image.width};
  ExtractorConfig cfg;
  cfg.max_width = image.width;
  cfg.max_height = image.height;
  cfg.simd = SimdMode::kScalar;
  FeatureExtractor reference;
  ASSERT_EQ(reference.init(cfg), Status::kOk);
  auto expected = std::make_unique<FeatureFrame>();
  ASSERT_EQ(reference.extract(view, *expected), Status::kOk);
  cfg.simd = SimdMode::kSse2;
  FeatureExtractor fx;
  ASSERT_EQ(fx.init(cfg), Status::kOk);
  EXPECT_EQ(fx.kernels().isa, SimdIsa::kSse2);
  auto got = std::make_unique<FeatureFrame>();
  ASSERT_EQ(fx.extract(view, *got), Status::kOk);
  ASSERT_GT(expected->count, 100);
  EXPECT_EQ(got->count, expected->count);
  EXPECT_TRUE(test::frame_bytes(*got) == test::frame_bytes(*expected))
      << "first difference at feature " << test::first_difference(*got, *expected);
}

TEST(FeatureExtractorSimd, EveryKernelTableTouchesNoHeapAfterInit) {
  ExtractorConfig cfg;
  cfg.max_width = 320;
  cfg.max_height = 240;
  cfg.levels = 3;
  auto frame = std::make_unique<FeatureFrame>();
  std::vector<test::Image> images;
  for (std::uint64_t s = 0; s < 3; ++s) images.push_back(test::render_mondrian(320, 240, 150, 80 + s));
  for (const simd::Kernels* k : simd::available_kernels()) {
    FeatureExtractor fx;
    ASSERT_EQ(fx.init(cfg, *k), Status::kOk);
    int total = 0;
    EXPECT_NO_HEAP({
      for (int i = 0; i < 30; ++i) {
        if (ok(fx.extract(images[static_cast<std::size_t>(i % 3)].view(), *frame))) total += frame->count;
      }
    });
    EXPECT_GT(total, 30 * 100) << simd_isa_name(k->isa);
  }
}

}  // namespace
}  // namespace cairn::vision
