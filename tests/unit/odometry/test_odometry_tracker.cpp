// Specification of the odometry tracker: wheel and gyro samples -> the motion model's inputs over the fusion
// horizon, in time order, with late, duplicate and out-of-horizon samples and stream timeouts handled.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <vector>

#include "cairn/odometry/odometry_tracker.hpp"
#include "cairn/test/alloc_guard.hpp"

namespace cairn::odometry {
namespace {

constexpr double kPi = std::numbers::pi;

Timestamp ms(std::int64_t v) { return Timestamp::from_ns(v * 1'000'000); }

WheelSample wheel(std::int64_t t_ms, std::int64_t left, std::int64_t right, bool first = false) {
  WheelSample s;
  s.time = ms(t_ms);
  s.left_ticks = left;
  s.right_ticks = right;
  s.first = first;
  return s;
}

GyroSample gyro(std::int64_t t_ms, double x, double y, double z) {
  GyroSample s;
  s.time = ms(t_ms);
  s.rate = {x, y, z};
  return s;
}

struct Piece {
  Timestamp end;
  estimation::RoverInput u;
};

std::vector<Piece> drain(OdometryTracker& tracker, Timestamp until) {
  std::vector<Piece> out;
  Piece p;
  while (tracker.next_input(until, p.u, p.end) == Status::kOk) out.push_back(p);
  return out;
}

OdometryTracker make_tracker(OdometryTrackerConfig c = {}) {
  OdometryTracker t;
  EXPECT_EQ(t.init(c), Status::kOk);
  return t;
}

TEST(WheelRates, OneRevolutionPerSecondOnBothWheelsIsTheWheelCircumferencePerSecond) {
  const WheelGeometry g{0.15, 0.60, 4096.0};
  const WheelRates straight = wheel_rates(4096, 4096, 1.0, g);
  EXPECT_NEAR(straight.forward_speed, 0.3 * kPi, 1e-12);  // 2 pi r
  EXPECT_NEAR(straight.yaw_rate, 0.0, 1e-15);
  // Right wheel one revolution, left still: v = c/2, omega = c / track = 0.3 pi / 0.6 = pi/2.
  const WheelRates turn = wheel_rates(0, 4096, 1.0, g);
  EXPECT_NEAR(turn.forward_speed, 0.15 * kPi, 1e-12);
  EXPECT_NEAR(turn.yaw_rate, kPi / 2.0, 1e-12);
  // Reverse over half a second: twice the speed, negative.
  EXPECT_NEAR(wheel_rates(-2048, -2048, 0.5, g).forward_speed, -0.3 * kPi, 1e-12);
}

TEST(OdometryTracker, ConsecutiveWheelSamplesGiveTheSpeedOfTheirTickDifferenceOverTheirInterval) {
  OdometryTracker t = make_tracker();
  // 100 Hz, right wheel 41 ticks and left 30 ticks per frame.
  for (int k = 0; k <= 10; ++k) ASSERT_EQ(t.push(wheel(10 * k, 30 * k, 41 * k, k == 0)), Status::kOk);
  const auto pieces = drain(t, ms(100));
  ASSERT_EQ(pieces.size(), 10u);
  const double m_per_tick = 0.3 * kPi / 4096.0;
  for (std::size_t i = 0; i < pieces.size(); ++i) {
    EXPECT_EQ(pieces[i].end, ms(10 * static_cast<std::int64_t>(i + 1)));
    EXPECT_TRUE(pieces[i].u.wheels_valid);
    EXPECT_FALSE(pieces[i].u.gyro_valid);  // no gyro sample at all
    EXPECT_NEAR(pieces[i].u.forward_speed, 0.5 * (30 + 41) * m_per_tick / 0.01, 1e-12);
    EXPECT_NEAR(pieces[i].u.wheel_yaw_rate, (41 - 30) * m_per_tick / 0.01 / 0.60, 1e-12);
  }
}

TEST(OdometryTracker, PiecesEndAtEverySampleTimeOfBothStreamsAndConserveTheDistance) {
  OdometryTrackerConfig c;
  c.fusion_horizon = Duration::seconds(1);  // the streams are pushed one after the other
  OdometryTracker t = make_tracker(c);
  // Wheels at 100 Hz with a varying speed, gyro at 200 Hz offset by 2 ms.
  std::int64_t ticks = 0;
  std::int64_t total_after_first = 0;
  for (int k = 0; k <= 20; ++k) {
    const std::int64_t step = k == 0 ? 0 : 10 + k;
    ticks += step;
    total_after_first += step;
    ASSERT_EQ(t.push(wheel(10 * k, ticks, ticks, k == 0)), Status::kOk);
  }
  for (int j = 0; j < 40; ++j) ASSERT_EQ(t.push(gyro(2 + 5 * j, 0.0, 0.0, 0.01 * j)), Status::kOk);
  const auto pieces = drain(t, ms(200));
  Timestamp previous = ms(0);  // the first sample opens the timeline
  double distance = 0.0;
  for (const Piece& p : pieces) {
    ASSERT_GT(p.end, previous);
    const std::int64_t end_ns = p.end.ns;
    // Every piece ends on a wheel time (multiple of 10 ms) or a gyro time (2 + 5j ms).
    const bool wheel_time = end_ns % 10'000'000 == 0;
    const bool gyro_time = (end_ns - 2'000'000) % 5'000'000 == 0;
    EXPECT_TRUE(wheel_time || gyro_time) << end_ns;
    if (p.u.wheels_valid) distance += p.u.forward_speed * (p.end - previous).seconds_f();
    previous = p.end;
  }
  EXPECT_EQ(previous, ms(200));
  EXPECT_EQ(pieces.size(), 20u + 40u);  // 20 wheel times + the 40 gyro times 2 .. 197 ms (none shared)
  EXPECT_NEAR(distance, static_cast<double>(total_after_first) * 0.3 * kPi / 4096.0, 1e-12);
}

TEST(OdometryTracker, TheGyroRateHoldsOverTheIntervalItClosesAndIsRotatedAndScaledIntoTheBody) {
  OdometryTrackerConfig c;
  // Sensor mounted with its x along body -y, y along body z, z along body -x; scale 2.
  // body = 2 * R * sensor with R rows: [0 0 -1; -1 0 0; 0 1 0].
  c.gyro.body_from_sensor = {0, 0, -1, -1, 0, 0, 0, 1, 0};
  c.gyro.scale = 2.0;
  c.use_wheels = false;
  OdometryTracker t = make_tracker(c);
  ASSERT_EQ(t.push(gyro(0, 0.0, 0.0, 0.0)), Status::kOk);
  ASSERT_EQ(t.push(gyro(5, 0.1, 0.2, 0.3)), Status::kOk);
  ASSERT_EQ(t.push(gyro(10, -0.4, 0.0, 0.0)), Status::kOk);
  const auto pieces = drain(t, ms(10));
  ASSERT_EQ(pieces.size(), 2u);
  EXPECT_EQ(pieces[0].end, ms(5));
  EXPECT_TRUE(pieces[0].u.gyro_valid);
  EXPECT_FALSE(pieces[0].u.wheels_valid);
  EXPECT_NEAR(pieces[0].u.gyro.x(), -0.6, 1e-15);
  EXPECT_NEAR(pieces[0].u.gyro.y(), -0.2, 1e-15);
  EXPECT_NEAR(pieces[0].u.gyro.z(), 0.4, 1e-15);
  EXPECT_NEAR(pieces[1].u.gyro.y(), 0.8, 1e-15);
  EXPECT_EQ(t.counters().wheel_timeouts, 0u);  // wheels not used: not a timeout
}

TEST(OdometryTracker, ALateSampleInsideTheHorizonIsInsertedInItsPlace) {
  OdometryTracker t = make_tracker();  // horizon 60 ms
  ASSERT_EQ(t.push(wheel(0, 0, 0, true)), Status::kOk);
  ASSERT_EQ(t.push(wheel(10, 100, 100)), Status::kOk);
  ASSERT_EQ(t.push(wheel(30, 400, 400)), Status::kOk);
  ASSERT_EQ(t.push(wheel(20, 150, 150)), Status::kOk);  // arrives after 30 ms
  EXPECT_EQ(t.counters().late_inserted, 1u);
  const auto pieces = drain(t, ms(30));
  ASSERT_EQ(pieces.size(), 3u);
  const double m_per_tick = 0.3 * kPi / 4096.0;
  EXPECT_NEAR(pieces[0].u.forward_speed, 100 * m_per_tick / 0.01, 1e-12);
  EXPECT_EQ(pieces[1].end, ms(20));
  EXPECT_NEAR(pieces[1].u.forward_speed, 50 * m_per_tick / 0.01, 1e-12);
  EXPECT_NEAR(pieces[2].u.forward_speed, 250 * m_per_tick / 0.01, 1e-12);
}

TEST(OdometryTracker, SamplesOlderThanTheHorizonOrAlreadyHandedOutAreDroppedAndCounted) {
  OdometryTracker t = make_tracker();  // horizon 60 ms
  ASSERT_EQ(t.push(gyro(0, 0, 0, 0)), Status::kOk);
  ASSERT_EQ(t.push(gyro(200, 0, 0, 0)), Status::kOk);
  EXPECT_EQ(t.push(gyro(139, 0, 0, 1)), Status::kStale);  // 61 ms behind the newest
  EXPECT_EQ(t.push(gyro(140, 0, 0, 1)), Status::kOk);     // exactly on the horizon
  const auto pieces = drain(t, ms(145));
  ASSERT_GE(pieces.size(), 2u);
  EXPECT_EQ(pieces[pieces.size() - 2].end, ms(140));
  EXPECT_EQ(pieces.back().end, ms(145));
  EXPECT_EQ(t.push(gyro(145, 0, 0, 1)), Status::kStale);  // inside an interval already handed out
  EXPECT_EQ(t.push(wheel(142, 0, 0, true)), Status::kStale);
  EXPECT_EQ(t.counters().late_dropped, 3u);
  EXPECT_EQ(t.counters().gyro_accepted, 3u);
}

TEST(OdometryTracker, ASecondSampleWithTheSameTimeIsADuplicate) {
  OdometryTracker t = make_tracker();
  ASSERT_EQ(t.push(wheel(10, 0, 0, true)), Status::kOk);
  ASSERT_EQ(t.push(wheel(20, 5, 5)), Status::kOk);
  EXPECT_EQ(t.push(wheel(20, 7, 7)), Status::kInvalidInput);
  EXPECT_EQ(t.push(wheel(10, 7, 7)), Status::kInvalidInput);  // a late duplicate too
  EXPECT_EQ(t.counters().duplicates, 2u);
  EXPECT_EQ(t.buffered_wheel(), 2u);
  const auto pieces = drain(t, ms(20));
  ASSERT_EQ(pieces.size(), 1u);
  EXPECT_NEAR(pieces[0].u.forward_speed, 5 * 0.3 * kPi / 4096.0 / 0.01, 1e-12);  // the first one counts
}

TEST(OdometryTracker, SilentWheelsHoldTheirSpeedUntilTheTimeoutThenFallBackToGyroOnly) {
  OdometryTrackerConfig c;  // wheel timeout 50 ms, gyro 25 ms
  c.fusion_horizon = Duration::seconds(1);
  OdometryTracker t = make_tracker(c);
  for (int k = 0; k <= 10; ++k) ASSERT_EQ(t.push(wheel(10 * k, 20 * k, 20 * k, k == 0)), Status::kOk);
  for (int j = 0; j <= 60; ++j) ASSERT_EQ(t.push(gyro(5 * j, 0, 0, 0.1)), Status::kOk);
  const auto pieces = drain(t, ms(300));
  const double v = 20 * 0.3 * kPi / 4096.0 / 0.01;
  bool saw_hold = false, saw_fallback = false;
  for (const Piece& p : pieces) {
    EXPECT_TRUE(p.u.gyro_valid) << p.end.ns;
    if (p.end <= ms(100)) {
      EXPECT_TRUE(p.u.wheels_valid);
    } else if (p.end <= ms(150)) {  // the last wheel sample is younger than the timeout: held
      EXPECT_TRUE(p.u.wheels_valid) << p.end.ns;
      EXPECT_NEAR(p.u.forward_speed, v, 1e-12);
      saw_hold = true;
    } else {
      EXPECT_FALSE(p.u.wheels_valid) << p.end.ns;
      EXPECT_EQ(p.u.forward_speed, 0.0);
      saw_fallback = true;
    }
  }
  EXPECT_TRUE(saw_hold);
  EXPECT_TRUE(saw_fallback);
  EXPECT_EQ(t.counters().wheel_timeouts, 30u);  // gyro pieces ending at 155 .. 300 ms
  EXPECT_EQ(t.counters().gyro_timeouts, 0u);
}

TEST(OdometryTracker, AGapLongerThanTheTimeoutInvalidatesTheIntervalItSpans) {
  OdometryTrackerConfig c;
  c.use_gyro = false;
  c.fusion_horizon = Duration::milliseconds(500);
  OdometryTracker t = make_tracker(c);
  ASSERT_EQ(t.push(wheel(0, 0, 0, true)), Status::kOk);
  ASSERT_EQ(t.push(wheel(10, 10, 10)), Status::kOk);
  ASSERT_EQ(t.push(wheel(210, 2010, 2010)), Status::kOk);  // 200 ms gap: 4x the timeout
  ASSERT_EQ(t.push(wheel(220, 2020, 2020)), Status::kOk);
  const auto pieces = drain(t, ms(220));
  // (0,10] valid, (10,60] held, (60,210] invalid, (210,220] valid again.
  ASSERT_EQ(pieces.size(), 4u);
  EXPECT_TRUE(pieces[0].u.wheels_valid);
  EXPECT_EQ(pieces[1].end, ms(60));
  EXPECT_TRUE(pieces[1].u.wheels_valid);
  EXPECT_EQ(pieces[2].end, ms(210));
  EXPECT_FALSE(pieces[2].u.wheels_valid);
  EXPECT_TRUE(pieces[3].u.wheels_valid);
  EXPECT_NEAR(pieces[3].u.forward_speed, 10 * 0.3 * kPi / 4096.0 / 0.01, 1e-12);
}

TEST(OdometryTracker, FaultedSamplesAndSequenceRestartsGiveNoWheelSpeedForTheirInterval) {
  OdometryTrackerConfig c;
  c.use_gyro = false;
  OdometryTracker t = make_tracker(c);
  ASSERT_EQ(t.push(wheel(0, 0, 0, true)), Status::kOk);
  ASSERT_EQ(t.push(wheel(10, 10, 10)), Status::kOk);
  WheelSample faulted = wheel(20, 20, 20);
  faulted.right_fault = true;
  ASSERT_EQ(t.push(faulted), Status::kOk);
  ASSERT_EQ(t.push(wheel(30, 0, 0, true)), Status::kOk);  // the decoder restarted: totals from 0 again
  ASSERT_EQ(t.push(wheel(40, 10, 10)), Status::kOk);
  const auto pieces = drain(t, ms(40));
  ASSERT_EQ(pieces.size(), 4u);
  EXPECT_TRUE(pieces[0].u.wheels_valid);
  EXPECT_FALSE(pieces[1].u.wheels_valid);
  EXPECT_FALSE(pieces[2].u.wheels_valid);  // not -20 ticks of reverse
  EXPECT_TRUE(pieces[3].u.wheels_valid);
  EXPECT_GT(pieces[3].u.forward_speed, 0.0);
}

TEST(OdometryTracker, ASampleAtAGivenStartIsAcceptedButNotOneAtTheEndOfAHandedOutInput) {
  OdometryTracker t = make_tracker();
  t.reset(ms(100));
  EXPECT_EQ(t.push(wheel(100, 0, 0, true)), Status::kOk);  // opens the timeline: nothing was handed out yet
  EXPECT_EQ(t.push(wheel(110, 10, 10)), Status::kOk);
  const auto pieces = drain(t, ms(110));
  ASSERT_EQ(pieces.size(), 1u);
  EXPECT_TRUE(pieces[0].u.wheels_valid);
  EXPECT_EQ(t.push(gyro(110, 0, 0, 0)), Status::kStale);  // its interval (.., 110] was handed out
  EXPECT_EQ(t.counters().late_dropped, 1u);
}

TEST(OdometryTracker, AGivenStartOpensTheTimelineBeforeTheFirstSample) {
  OdometryTracker t = make_tracker();
  t.reset(ms(-20));
  ASSERT_EQ(t.push(gyro(0, 0, 0, 0.5)), Status::kOk);
  ASSERT_EQ(t.push(wheel(0, 0, 0, true)), Status::kOk);
  const auto pieces = drain(t, ms(0));
  ASSERT_EQ(pieces.size(), 1u);
  EXPECT_EQ(pieces[0].end, ms(0));
  EXPECT_FALSE(pieces[0].u.wheels_valid);  // no tick difference before the first wheel sample
  EXPECT_TRUE(pieces[0].u.gyro_valid);     // 20 ms before the gyro sample: inside its timeout
  EXPECT_EQ(pieces[0].u.gyro.z(), 0.5);
}

TEST(OdometryTracker, WithNothingToSayTheInputSaysSoInsteadOfStalling) {
  OdometryTracker t = make_tracker();
  estimation::RoverInput u;
  Timestamp end;
  EXPECT_EQ(t.next_input(ms(100), u, end), Status::kEmpty);  // no start and no sample
  t.reset(ms(0));
  ASSERT_EQ(t.next_input(ms(100), u, end), Status::kOk);
  EXPECT_EQ(end, ms(100));
  EXPECT_FALSE(u.wheels_valid);
  EXPECT_FALSE(u.gyro_valid);
  EXPECT_EQ(t.next_input(ms(100), u, end), Status::kEmpty);
  EXPECT_EQ(t.next_input(ms(50), u, end), Status::kEmpty);  // never backwards
}

TEST(OdometryTracker, AFullBufferDropsAndCountsTheNewcomer) {
  OdometryTrackerConfig c;
  c.fusion_horizon = Duration::seconds(10);
  OdometryTracker t = make_tracker(c);
  for (std::size_t k = 0; k < kTrackerCapacity; ++k) {
    ASSERT_EQ(t.push(gyro(static_cast<std::int64_t>(k), 0, 0, 0)), Status::kOk);
  }
  EXPECT_EQ(t.push(gyro(1000, 0, 0, 0)), Status::kFull);
  EXPECT_EQ(t.counters().overflow, 1u);
  // Consuming frees the room again.
  (void)drain(t, ms(100));
  EXPECT_EQ(t.push(gyro(1000, 0, 0, 0)), Status::kOk);
}

TEST(OdometryTracker, NonFiniteRatesAndInvalidTimesAreRejected) {
  OdometryTracker t = make_tracker();
  EXPECT_EQ(t.push(gyro(0, std::nan(""), 0, 0)), Status::kInvalidInput);
  WheelSample w = wheel(0, 0, 0, true);
  w.time = Timestamp::invalid();
  EXPECT_EQ(t.push(w), Status::kInvalidInput);
  EXPECT_EQ(t.counters().invalid, 2u);
}

TEST(OdometryTracker, InvalidGeometryOrTimingIsAConfigurationError) {
  OdometryTracker t;
  OdometryTrackerConfig c;
  c.wheels.wheel_radius_m = 0.0;
  EXPECT_EQ(t.init(c), Status::kConfig);
  c = {};
  c.wheels.track_width_m = -1.0;
  EXPECT_EQ(t.init(c), Status::kConfig);
  c = {};
  c.gyro.scale = 0.0;
  EXPECT_EQ(t.init(c), Status::kConfig);
  c = {};
  c.gyro.body_from_sensor[4] = std::nan("");
  EXPECT_EQ(t.init(c), Status::kConfig);
  c = {};
  c.wheel_timeout = Duration{};
  EXPECT_EQ(t.init(c), Status::kConfig);
  EXPECT_EQ(t.init(OdometryTrackerConfig{}), Status::kOk);
}

TEST(OdometryTracker, TenMinutesOfSamplesWithLateArrivalsTouchNoHeap) {
  OdometryTracker t = make_tracker();
  estimation::RoverInput u;
  Timestamp end;
  std::uint64_t pieces = 0;
  double distance = 0.0;
  Timestamp previous = ms(0);
  // 10 min at 5 ms steps: a gyro sample each step, a wheel sample every other; every 7th wheel sample arrives one
  // wheel frame late (after the next one). The estimate consumes up to the fusion time every 10 ms.
  EXPECT_NO_HEAP({
    bool deferred = false;
    WheelSample late{};
    for (std::int64_t step = 0; step < 120'000; ++step) {
      const std::int64_t t_ms = 5 * step;
      if (step % 2 == 0) {
        const std::int64_t k = step / 2;
        const WheelSample w = wheel(t_ms, 10 * k, 12 * k, k == 0);
        if (k % 7 == 3 && !deferred) {
          late = w;
          deferred = true;
        } else {
          (void)t.push(w);
        }
      }
      (void)t.push(gyro(t_ms, 0.0, 0.0, 0.02));
      if (deferred && step % 2 == 0 && late.time < ms(t_ms)) {
        (void)t.push(late);
        deferred = false;
      }
      if (step % 2 == 1) {
        while (t.next_input(t.fusion_time(), u, end) == Status::kOk) {
          if (u.wheels_valid) distance += u.forward_speed * (end - previous).seconds_f();
          previous = end;
          ++pieces;
        }
      }
    }
  });
  EXPECT_GT(pieces, 100'000u);
  EXPECT_EQ(t.counters().late_dropped, 0u);
  EXPECT_GT(t.counters().late_inserted, 8000u);
  EXPECT_EQ(t.counters().overflow, 0u);
  EXPECT_EQ(t.counters().wheel_timeouts, 0u);
  // The cursor stops 60 ms behind the last sample; the distance is the ticks up to there: 11 ticks mean per 10 ms.
  const double expected_ticks = 11.0 * static_cast<double>(end.ns) / 1e7;
  EXPECT_NEAR(distance, expected_ticks * 0.3 * kPi / 4096.0, 1e-6);
}

}  // namespace
}  // namespace cairn::odometry
