// cairn-record's core on a real driver: the Aravis camera streaming from arv-fake-gv-camera on loopback is
// recorded, and the recording replays through drivers/replay with every frame, in order, at its size.
#include <gtest/gtest.h>

#include <filesystem>

#include "cairn/aravis/aravis_camera.hpp"
#include "cairn/clock/monotonic_clock.hpp"
#include "cairn/record/recorder.hpp"
#include "cairn/replay/replay_camera.hpp"
#include "cairn/test/fake_clock.hpp"
#include "fake_gv_camera.hpp"

namespace cairn::record {
namespace {
namespace fs = std::filesystem;

TEST(RecorderFakeGv, RecordsTheSimulatedGigECameraIntoAReplayableRecording) {
  if (!test::fake_gv_available()) GTEST_SKIP() << test::kFakeGvBinary << " is missing (Debian package aravis-tools)";
  test::FakeGvCamera sim;
  ASSERT_TRUE(sim.running());
  cairn::clock::MonotonicClock clock;
  aravis::AravisConfig config;
  config.device_id = "127.0.0.1";
  config.width = 320;
  config.height = 240;
  config.frame_rate_hz = 50.0;
  config.reopen_backoff_initial = Duration::milliseconds(500);
  aravis::AravisCamera camera(config, clock);
  const Status started = camera.start();
  ASSERT_TRUE(ok(started) || started == Status::kDeviceLost) << camera.last_error();

  const fs::path dir = fs::path(::testing::TempDir()) / "cairn-record-fake-gv";
  fs::remove_all(dir);
  RecorderOptions options;
  options.out = dir;
  options.description.camera.rate_hz = 50.0;
  Recorder recorder;
  ASSERT_EQ(recorder.open(options, nullptr, &camera), Status::kOk) << recorder.last_error();
  const Timestamp deadline = clock.now() + Duration::seconds(10);
  while (recorder.counters().camera_frames < 25 && clock.now() < deadline) {
    ASSERT_EQ(recorder.poll(), Status::kOk);
    (void)clock.sleep_until(clock.now() + Duration::milliseconds(2));
  }
  (void)camera.stop();
  ASSERT_EQ(recorder.close(), Status::kOk) << recorder.last_error();
  std::printf("[ measured ] %llu frames recorded, %llu camera errors\n",
              static_cast<unsigned long long>(recorder.counters().camera_frames),
              static_cast<unsigned long long>(recorder.counters().camera_errors));
  ASSERT_GE(recorder.counters().camera_frames, 25U) << camera.last_error();

  test::FakeClock replay_clock(Timestamp::from_ns(0));
  replay::ReplayCamera replayed(replay_clock);
  replay::ReplayCameraConfig replay_config;
  replay_config.directory = (dir / "camera0").string();
  ASSERT_EQ(replayed.open(replay_config), Status::kOk);
  ASSERT_EQ(replayed.frame_count(), recorder.counters().camera_frames);
  ASSERT_EQ(replayed.start(), Status::kOk);
  std::int64_t previous = 0;
  for (std::size_t i = 0; i < replayed.frame_count(); ++i) {
    replay_clock.set(replayed.frame_time(i));
    hal::CameraFrame f;
    ASSERT_EQ(replayed.acquire_latest(f), Status::kOk) << i;
    EXPECT_GT(f.time.ns, previous);
    previous = f.time.ns;
    EXPECT_EQ(f.image.width, 320);
    EXPECT_EQ(f.image.height, 240);
    ASSERT_EQ(replayed.release(f.handle), Status::kOk);
  }
  fs::remove_all(dir);
}

}  // namespace
}  // namespace cairn::record
