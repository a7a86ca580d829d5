// cairn-record's core against fake sources: what it writes must read back through the replay drivers exactly
// (the same frames, times and pixels), a cut recording must stay consistent, and it never overwrites.
#include "cairn/record/recorder.hpp"

#include <gtest/gtest.h>

#include <array>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "cairn/replay/candump_reader.hpp"
#include "cairn/replay/replay_camera.hpp"
#include "cairn/replay/recording.hpp"
#include "cairn/test/fake_clock.hpp"
#include "cairn/test/fake_devices.hpp"

namespace cairn::record {
namespace {
namespace fs = std::filesystem;

using FakeCan = test::ScriptedCanBus;
using FakeCamera = test::ScriptedCamera;

hal::CanFrame frame(std::uint32_t id, std::int64_t time_us, std::uint8_t seed) {
  hal::CanFrame f{};
  f.id = id;
  f.len = 8;
  for (std::uint8_t i = 0; i < 8; ++i) f.data[i] = static_cast<std::uint8_t>(seed + 17 * i);
  f.time = Timestamp::from_ns(time_us * 1000);
  return f;
}

class RecorderTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir = fs::path(::testing::TempDir()) /
          ("cairn-record-" + std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()));
    fs::remove_all(dir);
    options.out = dir;
    options.can_interface = "can1";
    options.description.camera.intrinsics = {400, 400, 319.5, 239.5};
    options.description.camera.rate_hz = 15;
  }
  void TearDown() override { fs::remove_all(dir); }
  fs::path dir;
  RecorderOptions options;
};

TEST_F(RecorderTest, CanFramesReadBackThroughTheReplayParserWithTheirTimes) {
  FakeCan can;
  for (int i = 0; i < 150; ++i) can.pending.push_back(frame(0x130 + (i % 3), 1'000'000'000 + 1234LL * i, static_cast<std::uint8_t>(i)));
  options.can_batch = 64;
  Recorder r;
  ASSERT_EQ(r.open(options, &can, nullptr), Status::kOk);
  for (int i = 0; i < 5; ++i) ASSERT_EQ(r.poll(), Status::kOk);
  ASSERT_EQ(r.close(), Status::kOk);
  EXPECT_EQ(r.counters().can_frames, 150U);

  replay::CandumpReader reader;
  ASSERT_EQ(reader.open((dir / "can.log").c_str()), Status::kOk);
  hal::CanFrame got{};
  candump::IfaceName iface;
  for (const hal::CanFrame& want : can.pending) {
    ASSERT_EQ(reader.next(got, iface, 10), Status::kOk);
    EXPECT_EQ(got.id, want.id);
    EXPECT_EQ(got.len, want.len);
    EXPECT_EQ(got.time.ns, want.time.ns);  // microsecond times survive candump's 6 digits exactly
    EXPECT_EQ(std::memcmp(got.data.data(), want.data.data(), 8), 0);
    EXPECT_EQ(iface.view(), "can1");
  }
  EXPECT_EQ(reader.next(got, iface, 10), Status::kEmpty);
  EXPECT_EQ(reader.malformed().count, 0U);
}

TEST_F(RecorderTest, CameraFramesReplayWithTheirTimesAndPixelsAndPaddingIsDropped) {
  FakeCamera camera(64, 48, 80);  // 16 bytes of row padding the recording must not contain
  for (int k = 0; k < 6; ++k) camera.times.push_back(2'000'000'000 + 66'666'667LL * k);
  Recorder r;
  ASSERT_EQ(r.open(options, nullptr, &camera), Status::kOk);
  for (int i = 0; i < 10; ++i) ASSERT_EQ(r.poll(), Status::kOk);
  ASSERT_EQ(r.close(), Status::kOk);
  EXPECT_EQ(r.counters().camera_frames, 6U);
  EXPECT_FALSE(camera.held()) << "every frame goes back to the driver's pool";

  test::FakeClock clock(Timestamp::from_ns(0));
  replay::ReplayCamera replayed(clock);
  replay::ReplayCameraConfig config;
  config.directory = (dir / "camera0").string();
  ASSERT_EQ(replayed.open(config), Status::kOk);
  ASSERT_EQ(replayed.frame_count(), 6U);
  ASSERT_EQ(replayed.start(), Status::kOk);
  for (std::size_t k = 0; k < 6; ++k) {
    clock.set(Timestamp::from_ns(camera.times[k]));
    hal::CameraFrame f;
    ASSERT_EQ(replayed.acquire_latest(f), Status::kOk);
    EXPECT_EQ(f.time.ns, camera.times[k]);
    ASSERT_EQ(f.image.width, 64);
    ASSERT_EQ(f.image.height, 48);
    for (std::int32_t y = 0; y < 48; y += 7) {
      for (std::int32_t x = 0; x < 64; x += 5) ASSERT_EQ(f.image.at(x, y), FakeCamera::value(x, y, k)) << x << "," << y;
    }
    ASSERT_EQ(replayed.release(f.handle), Status::kOk);
  }
  EXPECT_EQ(replay::recording_start(dir.string()).value().ns, camera.times[0]);
  std::ifstream yaml(dir / "recording.yaml");
  const std::string text((std::istreambuf_iterator<char>(yaml)), std::istreambuf_iterator<char>());
  EXPECT_NE(text.find("image_size: [64, 48]"), std::string::npos) << "the size the camera delivered:\n" << text;
  EXPECT_NE(text.find("6 camera frames"), std::string::npos) << text;
  EXPECT_EQ(text.find("groundtruth:"), std::string::npos) << "no ground truth was recorded";
}

TEST_F(RecorderTest, ACutRecordingIndexesOnlyFramesThatAreOnDisk) {
  FakeCamera camera(32, 24, 32);
  for (int k = 0; k < 3; ++k) camera.times.push_back(5'000'000'000 + 100'000'000LL * k);
  {
    Recorder r;
    ASSERT_EQ(r.open(options, nullptr, &camera), Status::kOk);
    for (int i = 0; i < 3; ++i) ASSERT_EQ(r.poll(), Status::kOk);
    // No close(): the process died here. The destructor only closes the files.
  }
  test::FakeClock clock(Timestamp::from_ns(0));
  replay::ReplayCamera replayed(clock);
  replay::ReplayCameraConfig config;
  config.directory = (dir / "camera0").string();
  ASSERT_EQ(replayed.open(config), Status::kOk);
  EXPECT_EQ(replayed.frame_count(), 3U);
  EXPECT_TRUE(fs::exists(dir / "recording.yaml")) << "written at open, so a cut recording is still a recording";
}

TEST_F(RecorderTest, FramesNotAfterThePreviousOneAreCountedNotIndexed) {
  FakeCamera camera(16, 16, 16);
  camera.times = {1'000, 2'000, 2'000, 1'500, 3'000};
  Recorder r;
  ASSERT_EQ(r.open(options, nullptr, &camera), Status::kOk);
  for (int i = 0; i < 6; ++i) ASSERT_EQ(r.poll(), Status::kOk);
  ASSERT_EQ(r.close(), Status::kOk);
  EXPECT_EQ(r.counters().camera_frames, 3U);
  EXPECT_EQ(r.counters().out_of_order_frames, 2U);
  EXPECT_FALSE(camera.held());
}

TEST_F(RecorderTest, ANonEmptyDirectoryIsNeverOverwritten) {
  fs::create_directories(dir);
  std::ofstream(dir / "keep.txt") << "precious";
  FakeCan can;
  Recorder r;
  EXPECT_EQ(r.open(options, &can, nullptr), Status::kConfig);
  EXPECT_NE(r.last_error().find("not empty"), std::string::npos) << r.last_error();
  EXPECT_FALSE(fs::exists(dir / "can.log"));
}

}  // namespace
}  // namespace cairn::record
