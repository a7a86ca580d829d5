// The fault decorators do what their plan says, to the frame, reproducibly for a seed, and without heap use.
#include <gtest/gtest.h>

#include <algorithm>
#include <vector>

#include "cairn/fault/fault_camera.hpp"
#include "cairn/fault/fault_can_bus.hpp"
#include "cairn/fault/fault_link.hpp"
#include "cairn/test/alloc_guard.hpp"
#include "cairn/test/fake_clock.hpp"
#include "cairn/test/fake_devices.hpp"

namespace cairn::fault {
namespace {

constexpr std::int64_t kT0 = 1'000'000'000'000;  // 1000 s, as the simulator's recordings start

// 100 Hz frames for `seconds`: id 0x130, byte 0 = index (mod 256), bytes 6/7 the rover ICD's counter/checksum slots.
std::vector<hal::CanFrame> frames_at_100hz(int seconds) {
  std::vector<hal::CanFrame> out;
  for (int i = 0; i < seconds * 100; ++i) {
    hal::CanFrame f{};
    f.id = 0x130;
    f.len = 8;
    f.data[0] = static_cast<std::uint8_t>(i);
    f.data[1] = static_cast<std::uint8_t>(i >> 8);
    f.data[6] = static_cast<std::uint8_t>((i % 16) << 4);
    f.data[7] = 0x5A;
    f.time = Timestamp::from_ns(kT0 + 10'000'000LL * i);
    out.push_back(f);
  }
  return out;
}

int index_of(const hal::CanFrame& f) { return f.data[0] | (f.data[1] << 8); }

std::vector<hal::CanFrame> drain(FaultCanBus& bus, int calls = 10000) {
  std::vector<hal::CanFrame> got;
  std::array<hal::CanFrame, 16> batch{};
  for (int c = 0; c < calls; ++c) {
    std::size_t n = 0;
    EXPECT_EQ(bus.receive(batch, n), Status::kOk);
    for (std::size_t i = 0; i < n; ++i) got.push_back(batch[i]);
  }
  return got;
}

TEST(FaultCanBus, SilenceLosesExactlyTheFramesInsideTheWindow) {
  test::ScriptedCanBus inner;
  inner.pending = frames_at_100hz(10);
  CanFaultPlan plan;
  plan.silence[0] = {2.0, 1.5};
  FaultCanBus bus(inner, plan);
  const auto got = drain(bus, 200);
  ASSERT_EQ(got.size(), 1000U - 150U);
  for (const auto& f : got) {
    const double t = (f.time.ns - kT0) * 1e-9;
    EXPECT_FALSE(t >= 2.0 - 1e-9 && t < 3.5 - 1e-9) << t;
  }
  EXPECT_EQ(bus.fault_counters().silenced, 150U);
}

TEST(FaultCanBus, ABurstHoldsItsFramesAndReleasesThemInOrderAfterIt) {
  test::ScriptedCanBus inner;
  inner.pending = frames_at_100hz(5);
  CanFaultPlan plan;
  plan.burst[0] = {1.0, 0.5};
  FaultCanBus bus(inner, plan);
  std::vector<int> order;
  std::array<hal::CanFrame, 8> batch{};
  bool saw_burst = false;
  for (int c = 0; c < 400; ++c) {
    std::size_t n = 0;
    ASSERT_EQ(bus.receive(batch, n), Status::kOk);
    if (n == batch.size() && index_of(batch[0]) >= 100 && index_of(batch[0]) < 150) saw_burst = true;
    for (std::size_t i = 0; i < n; ++i) order.push_back(index_of(batch[i]));
  }
  ASSERT_EQ(order.size(), 500U) << "a burst delays frames, it loses none";
  for (std::size_t i = 0; i < order.size(); ++i) EXPECT_EQ(order[i], static_cast<int>(i));
  EXPECT_TRUE(saw_burst) << "the held frames arrive together, filling a whole read";
  EXPECT_EQ(bus.fault_counters().held_in_bursts, 50U);
}

TEST(FaultCanBus, CorruptionDuplicatesAndReorderingFollowTheSeedAndTheRates) {
  CanFaultPlan plan;
  plan.seed = 42;
  plan.corrupt_checksum = 0.05;
  plan.corrupt_counter = 0.05;
  plan.wrong_dlc = 0.02;
  plan.unknown_id = 0.02;
  plan.duplicate = 0.03;
  plan.reorder = 0.03;
  const auto run = [&] {
    test::ScriptedCanBus inner;
    inner.pending = frames_at_100hz(60);
    FaultCanBus bus(inner, plan);
    auto got = drain(bus, 600);
    return std::make_pair(got, bus.fault_counters());
  };
  const auto [a, ca] = run();
  const auto [b, cb] = run();
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    ASSERT_EQ(a[i].id, b[i].id);
    ASSERT_EQ(a[i].len, b[i].len);
    ASSERT_EQ(a[i].data, b[i].data) << "same seed, same faults";
  }
  const double n = 6000.0;
  EXPECT_NEAR(ca.corrupted_checksums / n, 0.05, 0.012);
  EXPECT_NEAR(ca.corrupted_counters / n, 0.05, 0.012);
  EXPECT_NEAR(ca.wrong_dlcs / n, 0.02, 0.008);
  EXPECT_NEAR(ca.unknown_ids / n, 0.02, 0.008);
  EXPECT_NEAR(ca.duplicates / n, 0.03, 0.01);
  EXPECT_NEAR(ca.reordered / n, 0.03, 0.01);
  // What the counters say is what happened to the frames.
  // Distinct source frames (a duplicate repeats its frame's faults, so count each index once).
  std::vector<bool> bad_checksum(6000), short_frame(6000), unknown(6000);
  std::uint64_t backwards = 0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    const auto k = static_cast<std::size_t>(index_of(a[i]));
    bad_checksum[k] = bad_checksum[k] || a[i].data[7] != 0x5A;
    short_frame[k] = short_frame[k] || a[i].len != 8;
    unknown[k] = unknown[k] || a[i].id == plan.unknown_id_value;
    if (i > 0 && a[i].time < a[i - 1].time) ++backwards;
  }
  const auto count = [](const std::vector<bool>& v) { return static_cast<std::uint64_t>(std::count(v.begin(), v.end(), true)); };
  EXPECT_EQ(a.size(), 6000U + ca.duplicates);
  EXPECT_EQ(count(bad_checksum), ca.corrupted_checksums);
  EXPECT_EQ(count(unknown), ca.unknown_ids);
  EXPECT_EQ(count(short_frame), ca.wrong_dlcs);
  EXPECT_EQ(backwards, ca.reordered) << "each reordered frame arrives after a newer one";
  plan.seed = 43;
  const auto [c, cc] = run();
  EXPECT_NE(cc.corrupted_checksums, ca.corrupted_checksums) << "another seed, other faults";
}

TEST(FaultCanBus, TimeJumpsShiftFrameTimesOnlyInsideTheirWindow) {
  test::ScriptedCanBus inner;
  inner.pending = frames_at_100hz(4);
  CanFaultPlan plan;
  plan.time_jumps[0] = {{1.0, 1.0}, -0.5};
  plan.time_jumps[1] = {{3.0, 0.5}, 2.0};
  FaultCanBus bus(inner, plan);
  const auto got = drain(bus, 100);
  ASSERT_EQ(got.size(), 400U);
  for (const auto& f : got) {
    const std::int64_t nominal = kT0 + 10'000'000LL * index_of(f);
    const double t = (nominal - kT0) * 1e-9;
    std::int64_t want = nominal;
    if (t >= 1.0 - 1e-9 && t < 2.0 - 1e-9) want -= 500'000'000;
    if (t >= 3.0 - 1e-9 && t < 3.5 - 1e-9) want += 2'000'000'000;
    EXPECT_EQ(f.time.ns, want) << index_of(f);
  }
  EXPECT_EQ(bus.fault_counters().time_shifted, 150U);
}

TEST(FaultCanBus, ReceivingThroughFaultsDoesNotTouchTheHeap) {
  test::ScriptedCanBus inner;
  inner.pending = frames_at_100hz(600);  // 10 minutes at 100 Hz
  CanFaultPlan plan;
  plan.silence[0] = {10.0, 5.0};
  plan.burst[0] = {100.0, 2.0};
  plan.corrupt_checksum = plan.duplicate = plan.reorder = 0.05;
  FaultCanBus bus(inner, plan);
  std::array<hal::CanFrame, 32> batch{};
  std::size_t total = 0;
  EXPECT_NO_HEAP({
    for (int c = 0; c < 4000; ++c) {
      std::size_t n = 0;
      (void)bus.receive(batch, n);
      total += n;
    }
  });
  EXPECT_GT(total, 55'000U);
  EXPECT_EQ(bus.fault_counters().queue_overflows, 0U);
}

class FaultCameraTest : public ::testing::Test {
 protected:
  FaultCameraTest() : inner(32, 24, 40) {
    for (int k = 0; k < 30; ++k) inner.times.push_back(kT0 + 100'000'000LL * k);  // 10 Hz
  }
  std::vector<hal::CameraFrame> run(FaultCamera& camera, std::vector<std::vector<std::uint8_t>>* images = nullptr) {
    std::vector<hal::CameraFrame> got;
    for (int i = 0; i < 40; ++i) {
      hal::CameraFrame f;
      const Status s = camera.acquire_latest(f);
      if (s != Status::kOk) continue;
      got.push_back(f);
      if (images != nullptr) images->emplace_back(f.image.data, f.image.data + 32 * 24);
      EXPECT_EQ(camera.release(f.handle), Status::kOk);
      EXPECT_FALSE(inner.held()) << "the inner frame goes back at once";
    }
    return got;
  }
  test::ScriptedCamera inner;
};

TEST_F(FaultCameraTest, DropWindowsFrozenBlackAndSaturatedFramesAreWhatThePlanSays) {
  CameraFaultPlan plan;
  plan.dropped[0] = {0.5, 0.3};    // frames 5, 6, 7
  plan.frozen[0] = {1.0, 0.3};     // frames 10, 11, 12 repeat frame 9
  plan.black[0] = {2.0, 0.2};      // 20, 21
  plan.saturated[0] = {2.5, 0.1};  // 25
  FaultCamera camera(inner, plan);
  ASSERT_EQ(camera.init(2, 64, 64), Status::kOk);
  std::vector<std::vector<std::uint8_t>> images;
  const auto got = run(camera, &images);
  ASSERT_EQ(got.size(), 27U);
  EXPECT_EQ(camera.fault_counters().dropped, 3U);
  for (std::size_t i = 0; i < got.size(); ++i) {
    const auto k = static_cast<std::size_t>((got[i].time.ns - kT0) / 100'000'000);
    ASSERT_FALSE(k >= 5 && k <= 7);
    const std::size_t source = (k >= 10 && k <= 12) ? 9 : k;
    for (std::int32_t y = 0; y < 24; y += 5) {
      for (std::int32_t x = 0; x < 32; x += 3) {
        std::uint8_t want = test::ScriptedCamera::value(x, y, source);
        if (k == 20 || k == 21) want = 0;
        if (k == 25) want = 255;
        ASSERT_EQ(images[i][static_cast<std::size_t>(y * 32 + x)], want) << "frame " << k;
      }
    }
  }
  EXPECT_EQ(camera.fault_counters().frozen, 3U);
  EXPECT_EQ(camera.fault_counters().black, 2U);
  EXPECT_EQ(camera.fault_counters().saturated, 1U);
}

TEST_F(FaultCameraTest, RandomDropsFollowTheSeedAndTimeJumpsShiftFrameTimes) {
  CameraFaultPlan plan;
  plan.seed = 7;
  plan.drop = 0.3;
  plan.time_jumps[0] = {{1.0, 1.0}, 5.0};
  FaultCamera a(inner, plan);
  ASSERT_EQ(a.init(2, 32, 24), Status::kOk);
  const auto first = run(a);
  test::ScriptedCamera inner2(32, 24, 40);
  inner2.times = inner.times;
  FaultCamera b(inner2, plan);
  ASSERT_EQ(b.init(2, 32, 24), Status::kOk);
  std::vector<hal::CameraFrame> second;
  for (int i = 0; i < 40; ++i) {
    hal::CameraFrame f;
    if (b.acquire_latest(f) == Status::kOk) {
      second.push_back(f);
      ASSERT_EQ(b.release(f.handle), Status::kOk);
    }
  }
  ASSERT_EQ(first.size(), second.size());
  EXPECT_LT(first.size(), 27U);
  EXPECT_GT(first.size(), 12U);
  for (std::size_t i = 0; i < first.size(); ++i) {
    EXPECT_EQ(first[i].sequence, second[i].sequence);
    const auto k = static_cast<std::int64_t>(first[i].sequence);
    const std::int64_t nominal = kT0 + 100'000'000LL * k;
    EXPECT_EQ(first[i].time.ns, (k >= 10 && k < 20) ? nominal + 5'000'000'000 : nominal);
  }
}

TEST_F(FaultCameraTest, FramesLargerThanThePoolAreDroppedAndNothingAllocatesAtRuntime) {
  FaultCamera small(inner, CameraFaultPlan{});
  ASSERT_EQ(small.init(2, 16, 16), Status::kOk);
  hal::CameraFrame f;
  EXPECT_EQ(small.acquire_latest(f), Status::kEmpty);
  EXPECT_EQ(small.fault_counters().dropped, 1U);
  EXPECT_FALSE(inner.held());

  test::ScriptedCamera long_inner(32, 24, 32);
  for (int k = 0; k < 5000; ++k) long_inner.times.push_back(kT0 + 10'000'000LL * k);
  CameraFaultPlan plan;
  plan.drop = 0.1;
  plan.frozen[0] = {5.0, 5.0};
  FaultCamera camera(long_inner, plan);
  ASSERT_EQ(camera.init(2, 32, 24), Status::kOk);
  int frames = 0;
  EXPECT_NO_HEAP({
    for (int i = 0; i < 5000; ++i) {
      hal::CameraFrame g;
      if (camera.acquire_latest(g) == Status::kOk) {
        ++frames;
        (void)camera.release(g.handle);
      }
    }
  });
  EXPECT_GT(frames, 4000);
}

TEST(FaultClockAndLink, TheClockJumpsInsideItsWindowAndTheLinkRefusesWhileDown) {
  test::FakeClock base(Timestamp::from_ns(kT0));
  std::array<TimeJump, kMaxWindows> jumps{};
  jumps[0] = {{2.0, 1.0}, -1.5};
  FaultClock clock(base, jumps);
  EXPECT_EQ(clock.now().ns, kT0);
  base.advance(Duration::milliseconds(2500));
  EXPECT_EQ(clock.now().ns, kT0 + 1'000'000'000) << "2.5 s in, the clock reads 1.5 s less";
  ASSERT_EQ(clock.sleep_until(clock.now() + Duration::milliseconds(100)), Status::kOk);
  EXPECT_EQ(base.now().ns, kT0 + 2'600'000'000) << "a sleep on the jumped timeline waits the same real time";
  base.advance(Duration::seconds(1));
  EXPECT_EQ(clock.now().ns, kT0 + 3'600'000'000);

  struct CountingLink final : hal::DatagramLink {
    std::uint64_t sent = 0;
    Status send(std::span<const std::uint8_t>) noexcept override {
      ++sent;
      return Status::kOk;
    }
    Status receive(std::span<std::uint8_t>, std::size_t& size) noexcept override {
      size = 0;
      return Status::kEmpty;
    }
    hal::DatagramCounters counters() const noexcept override { return {sent, 0, 0, 0, 0, 0}; }
  } inner;
  std::array<Window, kMaxWindows> down{};
  down[0] = {1.0, 2.0};
  test::FakeClock t(Timestamp::from_ns(kT0));
  FaultLink link(inner, t, down);
  const std::array<std::uint8_t, 4> packet{1, 2, 3, 4};
  int refused = 0;
  for (int i = 0; i < 40; ++i) {  // 10 Hz for 4 s
    if (link.send(packet) != Status::kOk) ++refused;
    t.advance(Duration::milliseconds(100));
  }
  EXPECT_EQ(refused, 20);
  EXPECT_EQ(inner.sent, 20U);
  EXPECT_EQ(link.counters().refused, 20U);
  EXPECT_EQ(link.counters().send_failures, 20U);
}

}  // namespace
}  // namespace cairn::fault
