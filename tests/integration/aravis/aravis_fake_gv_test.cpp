// The Aravis driver against Aravis's own GigE Vision simulator on loopback (a fresh simulator per test):
// real GVCP control, real GVSP streaming over UDP, packet loss injected by the simulator.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <cstdio>

#include <arv.h>

#include "cairn/aravis/aravis_camera.hpp"
#include "cairn/test/alloc_guard.hpp"
#include "cairn/clock/monotonic_clock.hpp"
#include "fake_gv_camera.hpp"

namespace cairn::aravis {
namespace {

using test::FakeGvCamera;
using cairn::clock::MonotonicClock;

#define REQUIRE_FAKE_GV()                                                                                  \
  do {                                                                                                     \
    if (!test::fake_gv_available()) {                                                                      \
      GTEST_SKIP() << test::kFakeGvBinary << " is missing (Debian package aravis-tools): no GigE simulator"; \
    }                                                                                                      \
  } while (false)

struct RunResult {
  int frames = 0;
  bool increasing = true;
  bool never_after_receipt = true;
  bool geometry_ok = true;
  bool pixels_vary = false;
  test::AllocCounts poll_heap{};
  double seconds = 0.0;
  Duration longest_call{};  // the executive must never be held up by the driver
};

// Polls like the executive would (every 2 ms) until `want` frames or `budget` elapsed.
RunResult poll_frames(AravisCamera& camera, MonotonicClock& clock, int want, Duration budget, std::int32_t width,
                      std::int32_t height, hal::PixelFormat format) {
  RunResult r;
  Timestamp last = Timestamp::invalid();
  const Timestamp begin = clock.now();
  while (r.frames < want && clock.now() - begin < budget) {
    hal::CameraFrame f;
    Status s = Status::kEmpty;
    const Timestamp call = clock.now();
    {
      // Counts our thread only: Aravis's stream thread allocates as it likes.
      test::AllocGuardScope guard;
      s = camera.acquire_latest(f);
      if (s == Status::kOk) (void)camera.release(f.handle);
      const test::AllocCounts c = guard.counts();
      r.poll_heap.allocations += c.allocations;
      r.poll_heap.deallocations += c.deallocations;
    }
    r.longest_call = std::max(r.longest_call, clock.now() - call);
    if (s == Status::kOk) {
      ++r.frames;
      if (last.valid() && !(f.time > last)) r.increasing = false;
      if (f.time > clock.now()) r.never_after_receipt = false;
      if (f.image.width != width || f.image.height != height || f.source_format != format) r.geometry_ok = false;
      if (f.image.at(0, 0) != f.image.at(width - 1, height - 1) || f.image.at(width / 2, 0) != f.image.at(0, 0)) {
        r.pixels_vary = true;
      }
      last = f.time;
    }
    (void)clock.sleep_until(clock.now() + Duration::milliseconds(2));
  }
  r.seconds = (clock.now() - begin).seconds_f();
  return r;
}

AravisConfig loopback_config() {
  AravisConfig c;
  c.device_id = "127.0.0.1";
  c.reopen_backoff_initial = Duration::milliseconds(500);
  c.reopen_backoff_max = Duration::seconds(2);
  return c;
}

// start() answers kDeviceLost until the simulator answers; the driver then retries from acquire_latest().
Status start_camera(AravisCamera& camera) {
  const Status s = camera.start();
  return s == Status::kDeviceLost ? Status::kOk : s;
}

TEST(AravisFakeGv, StreamsFiftyMono8FramesOfTheConfiguredRegionWithIncreasingTimestamps) {
  REQUIRE_FAKE_GV();
  FakeGvCamera sim;
  ASSERT_TRUE(sim.running());
  MonotonicClock clock;
  AravisConfig cfg = loopback_config();
  cfg.roi_x = 16;
  cfg.roi_y = 8;
  cfg.width = 320;
  cfg.height = 240;
  cfg.frame_rate_hz = 100.0;
  AravisCamera camera(cfg, clock);
  ASSERT_EQ(start_camera(camera), Status::kOk) << camera.last_error();
  const RunResult r = poll_frames(camera, clock, 50, Duration::seconds(8), 320, 240, hal::PixelFormat::kMono8);
  const AravisCounters& c = camera.aravis_counters();
  std::printf("[ measured ] %d frames in %.2f s; incomplete %llu (missing packets %llu), drops %llu, "
              "timestamp errors %llu, underruns %llu; poll-path heap calls on our thread: %llu alloc / %llu free\n",
              r.frames, r.seconds, static_cast<unsigned long long>(c.camera.incomplete),
              static_cast<unsigned long long>(c.missing_packets), static_cast<unsigned long long>(c.camera.drops),
              static_cast<unsigned long long>(c.camera.timestamp_errors),
              static_cast<unsigned long long>(c.stream_underruns),
              static_cast<unsigned long long>(r.poll_heap.allocations),
              static_cast<unsigned long long>(r.poll_heap.deallocations));
  EXPECT_GE(r.frames, 50) << camera.last_error();
  EXPECT_TRUE(r.increasing);
  EXPECT_TRUE(r.never_after_receipt);
  EXPECT_TRUE(r.geometry_ok);
  EXPECT_TRUE(r.pixels_vary) << "the simulator draws a gradient, not a flat image";
  EXPECT_EQ(camera.payload(), 320u * 240u);
  EXPECT_EQ(r.poll_heap.total(), 0u) << "acquire_latest/release allocated on the calling thread";
  EXPECT_EQ(camera.stop(), Status::kOk);
}

TEST(AravisFakeGv, StreamsMono16FullFrames) {
  REQUIRE_FAKE_GV();
  FakeGvCamera sim;
  ASSERT_TRUE(sim.running());
  MonotonicClock clock;
  AravisConfig cfg = loopback_config();
  cfg.format = hal::PixelFormat::kMono16;
  cfg.width = 512;
  cfg.height = 512;
  cfg.frame_rate_hz = 50.0;
  AravisCamera camera(cfg, clock);
  ASSERT_EQ(start_camera(camera), Status::kOk) << camera.last_error();
  const RunResult r = poll_frames(camera, clock, 20, Duration::seconds(8), 512, 512, hal::PixelFormat::kMono16);
  std::printf("[ measured ] Mono16 512x512: %d frames in %.2f s, incomplete %llu\n", r.frames, r.seconds,
              static_cast<unsigned long long>(camera.counters().incomplete));
  EXPECT_GE(r.frames, 20) << camera.last_error();
  EXPECT_TRUE(r.increasing);
  EXPECT_TRUE(r.geometry_ok);
  EXPECT_EQ(camera.payload(), 512u * 512u * 2u);
}

TEST(AravisFakeGv, SurvivesInjectedPacketLossCountingIncompleteFrames) {
  REQUIRE_FAKE_GV();
  // 0.5 % of GVSP packets lost: a 512x512 frame has ~190 packets, so about 40 % of frames arrive complete
  // (the simulator does not answer resend requests).
  FakeGvCamera sim(/*lost_per_thousand=*/5);
  ASSERT_TRUE(sim.running());
  MonotonicClock clock;
  AravisConfig cfg = loopback_config();
  cfg.width = 512;
  cfg.height = 512;
  cfg.frame_rate_hz = 100.0;
  AravisCamera camera(cfg, clock);
  ASSERT_EQ(start_camera(camera), Status::kOk) << camera.last_error();
  const RunResult r = poll_frames(camera, clock, 50, Duration::seconds(10), 512, 512, hal::PixelFormat::kMono8);
  const AravisCounters& c = camera.aravis_counters();
  std::printf("[ measured ] with 0.5%% GVSP loss: %d frames in %.2f s; incomplete %llu (missing packets %llu, "
              "timeout %llu, other %llu), drops %llu, frame-id discontinuities %llu; poll-path heap calls %llu\n",
              r.frames, r.seconds, static_cast<unsigned long long>(c.camera.incomplete),
              static_cast<unsigned long long>(c.missing_packets), static_cast<unsigned long long>(c.status_timeout),
              static_cast<unsigned long long>(c.status_other), static_cast<unsigned long long>(c.camera.drops),
              static_cast<unsigned long long>(c.frame_id_discontinuities),
              static_cast<unsigned long long>(r.poll_heap.total()));
  EXPECT_GE(r.frames, 50) << "complete frames keep coming under loss";
  EXPECT_TRUE(r.geometry_ok);
  EXPECT_TRUE(r.increasing);
  EXPECT_GT(c.camera.incomplete, 0u) << "the injected loss shows up as incomplete frames";
  EXPECT_EQ(c.camera.incomplete, c.missing_packets + c.status_timeout + c.status_other);
  EXPECT_GE(c.camera.drops, c.camera.incomplete) << "every incomplete frame is also a dropped one";
  EXPECT_EQ(r.poll_heap.total(), 0u) << "re-queueing failed buffers allocated on the calling thread";
}

TEST(AravisFakeGv, StalledStreamOfADeadCameraIsReopenedWhenTheCameraReturns) {
  REQUIRE_FAKE_GV();
  FakeGvCamera sim;
  ASSERT_TRUE(sim.running());
  MonotonicClock clock;
  AravisConfig cfg = loopback_config();
  cfg.width = 256;
  cfg.height = 256;
  cfg.frame_rate_hz = 100.0;
  cfg.stall_timeout = Duration::milliseconds(500);
  AravisCamera camera(cfg, clock);
  ASSERT_EQ(start_camera(camera), Status::kOk) << camera.last_error();
  ASSERT_GE(poll_frames(camera, clock, 10, Duration::seconds(5), 256, 256, hal::PixelFormat::kMono8).frames, 10);

  sim.kill_camera();
  const Timestamp killed = clock.now();
  hal::CameraFrame f;
  Duration longest{};
  while (camera.aravis_counters().stalls == 0 && clock.now() - killed < Duration::seconds(3)) {
    const Timestamp call = clock.now();
    if (camera.acquire_latest(f) == Status::kOk) (void)camera.release(f.handle);
    longest = std::max(longest, clock.now() - call);
    (void)clock.sleep_until(clock.now() + Duration::milliseconds(10));
  }
  const double lost_after = (clock.now() - killed).seconds_f();
  ASSERT_EQ(camera.aravis_counters().stalls, 1u) << "no stall detected within 3 s of killing the camera";
  EXPECT_FALSE(camera.streaming());

  // Meanwhile the reopen thread is stuck in Aravis's GVCP retries on the dead camera; the poll is not.
  sim.start(0);
  ASSERT_TRUE(sim.running());
  const Timestamp restarted = clock.now();
  const RunResult r = poll_frames(camera, clock, 10, Duration::seconds(20), 256, 256, hal::PixelFormat::kMono8);
  longest = std::max(longest, r.longest_call);
  std::printf("[ measured ] stall detected %.2f s after the kill; 10 frames %.2f s after the restart; "
              "reopen attempts %llu, failures %llu; longest acquire_latest %.1f ms\n",
              lost_after, (clock.now() - restarted).seconds_f(),
              static_cast<unsigned long long>(camera.aravis_counters().reopen_attempts),
              static_cast<unsigned long long>(camera.aravis_counters().reopen_failures), longest.seconds_f() * 1e3);
  EXPECT_GE(r.frames, 10);
  EXPECT_TRUE(r.increasing);
  EXPECT_GE(camera.counters().reopens, 1u);
  EXPECT_LT(longest, Duration::milliseconds(100)) << "teardown and reopen must not block the poll";
}

TEST(AravisFakeGv, ControlLostSignalTriggersAReopenOnTheNextPoll) {
  REQUIRE_FAKE_GV();
  FakeGvCamera sim;
  ASSERT_TRUE(sim.running());
  MonotonicClock clock;
  AravisConfig cfg = loopback_config();
  cfg.width = 256;
  cfg.height = 256;
  cfg.frame_rate_hz = 100.0;
  AravisCamera camera(cfg, clock);
  ASSERT_EQ(start_camera(camera), Status::kOk) << camera.last_error();
  ASSERT_GE(poll_frames(camera, clock, 5, Duration::seconds(5), 256, 256, hal::PixelFormat::kMono8).frames, 5);
  ASSERT_NE(camera.device(), nullptr);

  // What Aravis's heartbeat thread emits when the camera stops answering (5-15 s after the fact).
  g_signal_emit_by_name(camera.device(), "control-lost");
  hal::CameraFrame f;
  (void)camera.acquire_latest(f);
  EXPECT_EQ(camera.aravis_counters().control_lost, 1u);
  EXPECT_GE(camera.aravis_counters().reopen_attempts, 1u) << "the reopen is tried on that same poll";

  // The simulator refuses a new controller for ~4 s after the old one left: the backoff rides that out.
  const Timestamp lost = clock.now();
  const RunResult r = poll_frames(camera, clock, 5, Duration::seconds(12), 256, 256, hal::PixelFormat::kMono8);
  std::printf("[ measured ] after control-lost: 5 frames %.2f s later; reopen attempts %llu, failures %llu\n",
              (clock.now() - lost).seconds_f(),
              static_cast<unsigned long long>(camera.aravis_counters().reopen_attempts),
              static_cast<unsigned long long>(camera.aravis_counters().reopen_failures));
  EXPECT_GE(r.frames, 5);
  EXPECT_GE(camera.counters().reopens, 1u);
}

TEST(AravisFakeGv, SoftwareTriggerGivesOneFramePerTrigger) {
  REQUIRE_FAKE_GV();
  FakeGvCamera sim;
  ASSERT_TRUE(sim.running());
  MonotonicClock clock;
  AravisConfig cfg = loopback_config();
  cfg.width = 128;
  cfg.height = 128;
  cfg.trigger = Trigger::kSoftware;
  AravisCamera camera(cfg, clock);
  ASSERT_EQ(camera.start(), Status::kOk) << camera.last_error();
  hal::CameraFrame f;
  // Untriggered: nothing arrives (the simulator would otherwise run at 25 fps).
  const Timestamp quiet_end = clock.now() + Duration::milliseconds(300);
  int untriggered = 0;
  while (clock.now() < quiet_end) {
    if (camera.acquire_latest(f) == Status::kOk) {
      ++untriggered;
      (void)camera.release(f.handle);
    }
    (void)clock.sleep_until(clock.now() + Duration::milliseconds(5));
  }
  EXPECT_EQ(untriggered, 0);
  int frames = 0;
  for (int i = 0; i < 5; ++i) {
    ASSERT_EQ(camera.software_trigger(), Status::kOk) << camera.last_error();
    const Timestamp deadline = clock.now() + Duration::seconds(2);
    bool got = false;
    while (!got && clock.now() < deadline) {
      if (camera.acquire_latest(f) == Status::kOk) {
        got = true;
        (void)camera.release(f.handle);
      }
      (void)clock.sleep_until(clock.now() + Duration::milliseconds(2));
    }
    frames += got ? 1 : 0;
  }
  std::printf("[ measured ] software trigger: %d of 5 triggers gave a frame, %d untriggered frames\n", frames,
              untriggered);
  EXPECT_EQ(frames, 5);
}

}  // namespace
}  // namespace cairn::aravis
