// ReplayCamera: frames.csv + PGM frames into a fixed pool, due on a logical clock.
#include "cairn/replay/replay_camera.hpp"

#include <gtest/gtest.h>

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <array>
#include <cstdio>
#include <chrono>
#include <fstream>
#include <iterator>
#include <string>
#include <thread>
#include <vector>

#include "cairn/replay/pgm.hpp"
#include "cairn/replay/replay_clock.hpp"
#include "cairn/test/alloc_guard.hpp"
#include "temp_dir.hpp"

namespace cairn::replay {
namespace {

constexpr std::int32_t kW = 8;
constexpr const char* kCrossBuildSkip =
    "cross build: qemu-aarch64-static 7.2 hangs in pthread_create (the prefetch reader thread); run natively";
constexpr std::int32_t kH = 4;
Timestamp at_ms(std::int64_t ms) { return Timestamp::from_ns(1'000'000'000 + ms * 1'000'000); }

// A camera folder with `n` frames 50 ms apart, frame i filled with the value i.
std::string make_camera(const test::TempDir& dir, int n) {
  std::string csv = "timestamp_ns,filename\n";
  for (int i = 0; i < n; ++i) {
    std::string name = "f";  // appended piecewise: GCC 12 warns (-Wrestrict) on a chain of string '+'
    name += std::to_string(i);
    name += ".pgm";
    std::vector<std::uint8_t> px(kW * kH, static_cast<std::uint8_t>(i));
    px[1] = static_cast<std::uint8_t>(200 + i);
    EXPECT_EQ(write_pgm8(dir.file("cam/" + name).c_str(), kW, kH, px), Status::kOk);
    csv += std::to_string(at_ms(50 * i).ns);
    csv += ",";
    csv += name;
    csv += "\n";
  }
  dir.write("cam/frames.csv", csv);
  return dir.file("cam");
}

class ReplayCameraTest : public ::testing::Test {
 protected:
  ReplayCameraTest() : clock_(ReplayClockMode::kFast, at_ms(0)), camera_(clock_) {
    std::filesystem::create_directories(dir_.path() / "cam");
  }
  void open(int frames, std::uint32_t pool = 2, std::uint32_t prefetch_depth = 0) {
    ReplayCameraConfig c;
    c.directory = make_camera(dir_, frames);
    c.pool_size = pool;
    c.prefetch = prefetch_depth > 0;
    c.prefetch_depth = prefetch_depth;
    c.max_width = 64;
    c.max_height = 64;
    ASSERT_EQ(camera_.open(c), Status::kOk);
    ASSERT_EQ(camera_.start(), Status::kOk);
  }
  // One PGM named by `n` index lines 1 ms apart: the per-frame path (open, read, convert, hand out) without n files.
  void open_repeated_frame(int n, bool prefetch) {
    std::vector<std::uint8_t> px(32 * 24, 7);
    ASSERT_EQ(write_pgm8(dir_.file("cam/same.pgm").c_str(), 32, 24, px), Status::kOk);
    std::string csv = "timestamp_ns,filename\n";
    for (int i = 0; i < n; ++i) csv += std::to_string(at_ms(i).ns) + ",same.pgm\n";
    dir_.write("cam/frames.csv", csv);
    ReplayCameraConfig c;
    c.directory = dir_.file("cam");
    c.max_width = 64;
    c.max_height = 64;
    c.pool_size = 3;
    c.prefetch = prefetch;
    c.prefetch_depth = 8;
    ASSERT_EQ(camera_.open(c), Status::kOk);
    ASSERT_EQ(camera_.start(), Status::kOk);
  }
  // Steps the clock through the n frames, taking and releasing each, inside an armed allocation guard. With
  // prefetch it first waits (at most 1 s a frame) for the reader to have read the frame.
  void expect_every_frame_without_heap(int n) {
    std::uint64_t handed = 0;
    EXPECT_NO_HEAP({
      for (int i = 0; i < n; ++i) {
        for (int k = 0; k < 5000 && camera_.prefetching() &&
                        camera_.prefetch_counters().frames_read <= static_cast<std::uint64_t>(i);
             ++k) {
          std::this_thread::sleep_for(std::chrono::microseconds(200));
        }
        hal::CameraFrame f;
        if (camera_.acquire_latest(f) == Status::kOk) {
          ++handed;
          (void)camera_.release(f.handle);
        }
        (void)clock_.sleep_until(at_ms(i + 1));
      }
    });
    EXPECT_EQ(handed, static_cast<std::uint64_t>(n));
    EXPECT_EQ(camera_.counters().drops, 0u);
    EXPECT_TRUE(camera_.finished());
  }
  test::TempDir dir_;
  ReplayClock clock_;
  ReplayCamera camera_;
};

TEST_F(ReplayCameraTest, FirstFrameIsReadIntoAPoolSlotWithItsTimeAndSize) {
  open(3);
  EXPECT_EQ(camera_.frame_count(), 3u);
  hal::CameraFrame f;
  ASSERT_EQ(camera_.acquire_latest(f), Status::kOk);
  EXPECT_EQ(f.time, at_ms(0));
  EXPECT_EQ(f.sequence, 0u);
  EXPECT_EQ(f.source_format, hal::PixelFormat::kMono8);
  EXPECT_EQ(f.image.width, kW);
  EXPECT_EQ(f.image.height, kH);
  EXPECT_EQ(f.image.at(1, 0), 200);
  EXPECT_EQ(f.image.at(kW - 1, kH - 1), 0);
  hal::CameraFrame again;
  EXPECT_EQ(camera_.acquire_latest(again), Status::kEmpty);  // the next frame is not due yet
}

TEST_F(ReplayCameraTest, NotStartedCameraGivesNothing) {
  open(1);
  ASSERT_EQ(camera_.stop(), Status::kOk);
  hal::CameraFrame f;
  EXPECT_EQ(camera_.acquire_latest(f), Status::kEmpty);
}

TEST_F(ReplayCameraTest, OnlyTheNewestDueFrameIsHandedOutAndSkippedOnesAreDrops) {
  open(5);
  ASSERT_EQ(clock_.sleep_until(at_ms(160)), Status::kOk);  // frames 0..3 are due
  hal::CameraFrame f;
  ASSERT_EQ(camera_.acquire_latest(f), Status::kOk);
  EXPECT_EQ(f.sequence, 3u);
  EXPECT_EQ(f.image.at(0, 0), 3);
  EXPECT_EQ(f.image.at(1, 0), 203);
  EXPECT_EQ(f.time, at_ms(150));
  EXPECT_EQ(camera_.counters().drops, 3u);
  EXPECT_EQ(camera_.counters().frames, 1u);
}

TEST_F(ReplayCameraTest, HeldSlotsExhaustThePoolUntilReleased) {
  open(4, 2);
  hal::CameraFrame a;
  hal::CameraFrame b;
  hal::CameraFrame c;
  ASSERT_EQ(camera_.acquire_latest(a), Status::kOk);
  ASSERT_EQ(clock_.sleep_until(at_ms(50)), Status::kOk);
  ASSERT_EQ(camera_.acquire_latest(b), Status::kOk);
  EXPECT_NE(a.handle, b.handle);
  ASSERT_EQ(clock_.sleep_until(at_ms(100)), Status::kOk);
  EXPECT_EQ(camera_.acquire_latest(c), Status::kFull);
  EXPECT_EQ(camera_.counters().pool_exhausted, 1u);
  // The held images are untouched by the refused acquisition.
  EXPECT_EQ(a.image.at(0, 0), 0);
  EXPECT_EQ(b.image.at(0, 0), 1);
  ASSERT_EQ(camera_.release(a.handle), Status::kOk);
  ASSERT_EQ(camera_.acquire_latest(c), Status::kOk);  // the frame stayed due
  EXPECT_EQ(c.sequence, 2u);
  EXPECT_EQ(c.handle, a.handle);
  EXPECT_EQ(c.image.at(0, 0), 2);
  EXPECT_EQ(b.image.at(0, 0), 1);
}

TEST_F(ReplayCameraTest, ReleasingASlotNotHeldIsRejected) {
  open(1);
  EXPECT_EQ(camera_.release(0), Status::kInvalidInput);
  EXPECT_EQ(camera_.release(99), Status::kInvalidInput);
  hal::CameraFrame f;
  ASSERT_EQ(camera_.acquire_latest(f), Status::kOk);
  EXPECT_EQ(camera_.release(f.handle), Status::kOk);
  EXPECT_EQ(camera_.release(f.handle), Status::kInvalidInput);
}

bool wait_for_reader(const ReplayCamera& camera, std::uint64_t n);

TEST_F(ReplayCameraTest, MissingOrOversizedFramesAreCountedAsIncompleteAndSkipped) {
  std::vector<std::uint8_t> big(100 * 2, 1);
  ASSERT_EQ(write_pgm8(dir_.file("cam/big.pgm").c_str(), 100, 2, big), Status::kOk);  // wider than 64
  std::vector<std::uint8_t> ok_px(kW * kH, 9);
  ASSERT_EQ(write_pgm8(dir_.file("cam/ok.pgm").c_str(), kW, kH, ok_px), Status::kOk);
  dir_.write("cam/frames.csv", "timestamp_ns,filename\n1,missing.pgm\n2,big.pgm\n3,ok.pgm\n");
  for (const bool prefetch : {false, true}) {  // read in the caller, then by the reader thread
    if (prefetch && CAIRN_TEST_CROSS_BUILD) {
      std::printf("%s: the prefetch half is not run\n", kCrossBuildSkip);
      continue;
    }
    SCOPED_TRACE(prefetch ? "prefetch" : "read in the caller");
    ReplayClock clock(ReplayClockMode::kFast, Timestamp::from_ns(1));
    ReplayCamera cam(clock);
    ReplayCameraConfig c;
    c.directory = dir_.file("cam");
    c.max_width = 64;
    c.max_height = 64;
    c.prefetch = prefetch;
    ASSERT_EQ(cam.open(c), Status::kOk);
    ASSERT_EQ(cam.start(), Status::kOk);
    if (prefetch) {
      ASSERT_TRUE(wait_for_reader(cam, 3));
    }
    hal::CameraFrame f;
    EXPECT_EQ(cam.acquire_latest(f), Status::kInvalidInput);
    ASSERT_EQ(clock.sleep_until(Timestamp::from_ns(2)), Status::kOk);
    EXPECT_EQ(cam.acquire_latest(f), Status::kInvalidInput);
    ASSERT_EQ(clock.sleep_until(Timestamp::from_ns(3)), Status::kOk);
    ASSERT_EQ(cam.acquire_latest(f), Status::kOk);
    EXPECT_EQ(f.image.at(0, 0), 9);
    EXPECT_EQ(cam.counters().incomplete, 2u);
    EXPECT_TRUE(cam.finished());
  }
}

TEST_F(ReplayCameraTest, SixteenBitFramesAreScaledToEightBits) {
  std::vector<std::uint16_t> px(kW * kH, 0);
  px[0] = 65535;
  px[1] = 32768;
  px[2] = 257;
  ASSERT_EQ(write_pgm16(dir_.file("cam/a.pgm").c_str(), kW, kH, px), Status::kOk);
  dir_.write("cam/frames.csv", "timestamp_ns,filename\n" + std::to_string(at_ms(0).ns) + ",a.pgm\n");
  ReplayCameraConfig c;
  c.directory = dir_.file("cam");
  c.max_width = 64;
  c.max_height = 64;
  ASSERT_EQ(camera_.open(c), Status::kOk);
  ASSERT_EQ(camera_.start(), Status::kOk);
  hal::CameraFrame f;
  ASSERT_EQ(camera_.acquire_latest(f), Status::kOk);
  EXPECT_EQ(f.source_format, hal::PixelFormat::kMono16);
  EXPECT_EQ(f.image.at(0, 0), 255);
  EXPECT_EQ(f.image.at(1, 0), 128);
  EXPECT_EQ(f.image.at(2, 0), 1);
  EXPECT_EQ(f.image.at(3, 0), 0);
}

TEST_F(ReplayCameraTest, MalformedOrUnorderedIndexIsRejectedAtOpenWithItsLine) {
  ReplayCameraConfig c;
  c.directory = dir_.file("cam");
  dir_.write("cam/frames.csv", "timestamp_ns,filename\n10,a.pgm\n5,b.pgm\n");
  EXPECT_EQ(camera_.open(c), Status::kInvalidInput);
  EXPECT_EQ(camera_.bad_line(), 3u);
  dir_.write("cam/frames.csv", "timestamp_ns,filename\n10,a.pgm\nabc,b.pgm\n");
  EXPECT_EQ(camera_.open(c), Status::kInvalidInput);
  EXPECT_EQ(camera_.bad_line(), 3u);
  dir_.write("cam/frames.csv", "timestamp_ns,filename\n10\n");
  EXPECT_EQ(camera_.open(c), Status::kInvalidInput);
  EXPECT_EQ(camera_.bad_line(), 2u);
  c.pool_size = 0;
  EXPECT_EQ(camera_.open(c), Status::kConfig);
  c.pool_size = 2;
  c.directory = dir_.file("nothing");
  EXPECT_EQ(camera_.open(c), Status::kNotFound);
}

TEST_F(ReplayCameraTest, PgmHeaderCommentsAreAcceptedAndTruncatedFilesRejected) {
  dir_.write("cam/c.pgm", std::string("P5\n# made by hand\n2 2\n255\n") + "\x01\x02\x03\x04");
  dir_.write("cam/t.pgm", std::string("P5\n2 2\n255\n") + "\x01\x02");
  std::array<std::uint8_t, 4> px{};
  PgmInfo info;
  ASSERT_EQ(read_pgm(dir_.file("cam/c.pgm").c_str(), 8, 8, px, {}, info), Status::kOk);
  EXPECT_EQ(info.width, 2);
  EXPECT_EQ(px[3], 4);
  EXPECT_EQ(read_pgm(dir_.file("cam/t.pgm").c_str(), 8, 8, px, {}, info), Status::kInvalidInput);
  dir_.write("cam/p2.pgm", "P2\n2 2\n255\n1 2 3 4\n");
  EXPECT_EQ(read_pgm(dir_.file("cam/p2.pgm").c_str(), 8, 8, px, {}, info), Status::kInvalidInput);
}

TEST_F(ReplayCameraTest, TenThousandFramesReplayWithoutHeap) {
  ASSERT_TRUE(cairn::test::alloc_guard_active()) << "the allocation guard is not intercepting";
  open_repeated_frame(10'000, false);
  expect_every_frame_without_heap(10'000);
}

// Waits (bounded: 5 s) until the prefetch reader has read `n` files.
bool wait_for_reader(const ReplayCamera& camera, std::uint64_t n) {
  for (int i = 0; i < 5000; ++i) {
    if (camera.prefetch_counters().frames_read >= n) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  return false;
}

TEST_F(ReplayCameraTest, PrefetchHandsOutTheSameFramesAndReadsNoFurtherAheadThanItsDepth) {
  if (CAIRN_TEST_CROSS_BUILD) GTEST_SKIP() << kCrossBuildSkip;
  open(6, 2, 3);
  ASSERT_TRUE(camera_.prefetching());
  ASSERT_TRUE(wait_for_reader(camera_, 3));
  std::this_thread::sleep_for(std::chrono::milliseconds(30));
  EXPECT_EQ(camera_.prefetch_counters().frames_read, 3u) << "three staging slots: the reader waits for the consumer";
  hal::CameraFrame f;
  ASSERT_EQ(camera_.acquire_latest(f), Status::kOk);
  EXPECT_EQ(f.sequence, 0u);
  EXPECT_EQ(f.time, at_ms(0));
  EXPECT_EQ(f.image.at(1, 0), 200);
  ASSERT_EQ(camera_.release(f.handle), Status::kOk);
  EXPECT_EQ(camera_.acquire_latest(f), Status::kEmpty) << "frame 1 is not due yet";
  // Frames 1..3 due at once: the newest is handed out, 1 and 2 are drops, as without prefetch.
  ASSERT_EQ(clock_.sleep_until(at_ms(160)), Status::kOk);
  ASSERT_TRUE(wait_for_reader(camera_, 4));
  ASSERT_EQ(camera_.acquire_latest(f), Status::kOk);
  EXPECT_EQ(f.sequence, 3u);
  EXPECT_EQ(f.image.at(0, 0), 3);
  EXPECT_EQ(f.image.at(1, 0), 203);
  EXPECT_EQ(camera_.counters().drops, 2u);
  ASSERT_EQ(camera_.release(f.handle), Status::kOk);
  for (int i = 4; i < 6; ++i) {
    ASSERT_EQ(clock_.sleep_until(at_ms(50 * i)), Status::kOk);
    ASSERT_TRUE(wait_for_reader(camera_, static_cast<std::uint64_t>(i) + 1));
    ASSERT_EQ(camera_.acquire_latest(f), Status::kOk);
    EXPECT_EQ(f.sequence, static_cast<std::uint64_t>(i));
    EXPECT_EQ(f.image.at(0, 0), i);
    ASSERT_EQ(camera_.release(f.handle), Status::kOk);
  }
  EXPECT_TRUE(camera_.finished());
  EXPECT_EQ(camera_.counters().frames, 4u);
}

TEST_F(ReplayCameraTest, PrefetchWaitsForAFrameNotYetReadAndHandsItOutLate) {
  if (CAIRN_TEST_CROSS_BUILD) GTEST_SKIP() << kCrossBuildSkip;
  // Frame 1's file is a FIFO: the reader blocks on it until the test writes the image, as on a slow disk.
  std::vector<std::uint8_t> px(kW * kH, 5);
  ASSERT_EQ(write_pgm8(dir_.file("cam/f0.pgm").c_str(), kW, kH, px), Status::kOk);
  ASSERT_EQ(write_pgm8(dir_.file("late.pgm").c_str(), kW, kH, std::vector<std::uint8_t>(kW * kH, 6)), Status::kOk);
  ASSERT_EQ(::mkfifo(dir_.file("cam/f1.pgm").c_str(), 0600), 0);
  // Should the test stop early, an empty write end releases the blocked reader, so that the camera can close.
  struct ReleaseFifo {
    std::string path;
    ~ReleaseFifo() {
      const int fd = ::open(path.c_str(), O_WRONLY | O_NONBLOCK);
      if (fd >= 0) ::close(fd);
    }
  } release_fifo{dir_.file("cam/f1.pgm")};
  dir_.write("cam/frames.csv", "timestamp_ns,filename\n" + std::to_string(at_ms(0).ns) + ",f0.pgm\n" +
                                   std::to_string(at_ms(50).ns) + ",f1.pgm\n");
  ReplayCameraConfig c;
  c.directory = dir_.file("cam");
  c.max_width = 64;
  c.max_height = 64;
  c.prefetch = true;
  c.prefetch_depth = 4;
  ASSERT_EQ(camera_.open(c), Status::kOk);
  ASSERT_EQ(camera_.start(), Status::kOk);
  ASSERT_TRUE(wait_for_reader(camera_, 1));
  hal::CameraFrame f;
  ASSERT_EQ(camera_.acquire_latest(f), Status::kOk);
  ASSERT_EQ(camera_.release(f.handle), Status::kOk);
  ASSERT_EQ(clock_.sleep_until(at_ms(60)), Status::kOk);
  EXPECT_EQ(camera_.acquire_latest(f), Status::kEmpty) << "due, but the reader has not read it";
  EXPECT_EQ(camera_.prefetch_counters().waited_for_reader, 1u);
  EXPECT_FALSE(camera_.finished());
  {
    std::ifstream in(dir_.file("late.pgm"), std::ios::binary);
    const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    const int fd = ::open(dir_.file("cam/f1.pgm").c_str(), O_WRONLY);
    ASSERT_GE(fd, 0);
    ASSERT_EQ(::write(fd, bytes.data(), bytes.size()), static_cast<ssize_t>(bytes.size()));
    ::close(fd);
  }
  ASSERT_TRUE(wait_for_reader(camera_, 2));
  ASSERT_EQ(camera_.acquire_latest(f), Status::kOk);
  EXPECT_EQ(f.sequence, 1u);
  EXPECT_EQ(f.time, at_ms(50)) << "handed out late, with its own time";
  EXPECT_EQ(f.image.at(0, 0), 6);
  EXPECT_EQ(camera_.counters().drops, 0u);
  EXPECT_TRUE(camera_.finished());
}

TEST_F(ReplayCameraTest, PrefetchRefusesADepthOutOfRange) {
  if (CAIRN_TEST_CROSS_BUILD) GTEST_SKIP() << kCrossBuildSkip;
  ReplayCameraConfig c;
  c.directory = make_camera(dir_, 2);
  c.max_width = 64;  // 64 staging images of the default 2048 x 2048 would be 256 MiB
  c.max_height = 64;
  c.prefetch = true;
  c.prefetch_depth = 0;
  EXPECT_EQ(camera_.open(c), Status::kConfig);
  c.prefetch_depth = ReplayCamera::kMaxPrefetchDepth + 1;
  EXPECT_EQ(camera_.open(c), Status::kConfig);
  EXPECT_FALSE(camera_.prefetching());
  c.prefetch_depth = ReplayCamera::kMaxPrefetchDepth;
  EXPECT_EQ(camera_.open(c), Status::kOk);
  EXPECT_TRUE(camera_.prefetching());
}

TEST_F(ReplayCameraTest, TenThousandPrefetchedFramesReplayWithoutHeapInTheCallingThread) {
  if (CAIRN_TEST_CROSS_BUILD) GTEST_SKIP() << kCrossBuildSkip;
  ASSERT_TRUE(cairn::test::alloc_guard_active()) << "the allocation guard is not intercepting";
  open_repeated_frame(10'000, true);
  // The guard counts the calling (flight) thread: the reader thread is the driver's own, as Aravis's is
  // (ARCHITECTURE.md, "Memory"); it reads into the staging ring allocated at open().
  ASSERT_TRUE(wait_for_reader(camera_, 1));
  expect_every_frame_without_heap(10'000);
}

}  // namespace
}  // namespace cairn::replay
