// The V4L2 driver on a real capture device (vivid on a laptop: `modprobe vivid`). Skipped visibly where
// /dev/video0 does not exist (these CI machines). CAIRN_V4L2_DEVICE selects another node.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdlib>
#include <memory>
#include <string>

#include "cairn/clock/monotonic_clock.hpp"
#include "cairn/v4l2/v4l2_camera.hpp"

namespace cairn::v4l2 {
namespace {

using cairn::clock::MonotonicClock;

std::string device_path() {
  const char* env = std::getenv("CAIRN_V4L2_DEVICE");
  return env != nullptr ? std::string(env) : std::string("/dev/video0");
}

TEST(V4l2RealDevice, StreamsTenFramesWithIncreasingMonotonicTimestamps) {
  const std::string path = device_path();
  if (access(path.c_str(), R_OK | W_OK) != 0) {
    GTEST_SKIP() << path << " does not exist or is not accessible: no real V4L2 device here "
                 << "(load vivid with `modprobe vivid` to run this test)";
  }
  MonotonicClock clock;
  Status started = Status::kUnsupported;
  hal::PixelFormat used = hal::PixelFormat::kMono8;
  std::unique_ptr<V4l2Camera> camera;
  // vivid offers YUYV but also GREY and Y16; a webcam usually only YUYV.
  for (hal::PixelFormat f : {hal::PixelFormat::kMono8, hal::PixelFormat::kYuyv, hal::PixelFormat::kMono16}) {
    V4l2Config cfg;
    cfg.device = path;
    cfg.width = 640;
    cfg.height = 480;
    cfg.format = f;
    auto candidate = std::make_unique<V4l2Camera>(cfg, linux_syscalls(), clock);
    started = candidate->start();
    if (ok(started)) {
      used = f;
      camera = std::move(candidate);
      break;
    }
  }
  if (!camera) GTEST_SKIP() << path << " accepts none of GREY/YUYV/Y16 at 640x480: " << to_string(started);

  int received = 0;
  Timestamp last = Timestamp::invalid();
  const Timestamp deadline = clock.now() + Duration::seconds(5);
  while (received < 10 && clock.now() < deadline) {
    hal::CameraFrame f;
    const Status s = camera->acquire_latest(f);
    if (s == Status::kOk) {
      EXPECT_EQ(f.source_format, used);
      EXPECT_EQ(f.image.width, 640);
      EXPECT_EQ(f.image.height, 480);
      if (last.valid()) {
        EXPECT_GT(f.time, last);
      }
      // A CLOCK_MONOTONIC stamp lies in the recent past of our monotonic clock.
      EXPECT_LT(f.time, clock.now() + Duration::milliseconds(1));
      EXPECT_GT(f.time, clock.now() - Duration::seconds(1));
      last = f.time;
      ++received;
      EXPECT_EQ(camera->release(f.handle), Status::kOk);
    } else {
      (void)clock.sleep_until(clock.now() + Duration::milliseconds(5));
    }
  }
  EXPECT_EQ(received, 10);
  EXPECT_EQ(camera->v4l2_counters().clock_not_monotonic, 0u);
  EXPECT_EQ(camera->stop(), Status::kOk);
}

}  // namespace
}  // namespace cairn::v4l2
