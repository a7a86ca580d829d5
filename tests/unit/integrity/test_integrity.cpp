// fsw/integrity: the NIS window and its χ² bound, the episode limiter of events, the plausibility gate of decoded
// odometry, and the integrity monitor on a real RoverSlam (odometry only) with divergences injected into it.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <numbers>
#include <random>

#include "cairn/slam/rover_slam.hpp"
#include "cairn/integrity/episode_limiter.hpp"
#include "cairn/integrity/input_gate.hpp"
#include "cairn/integrity/integrity_monitor.hpp"
#include "cairn/integrity/nis_window.hpp"
#include "cairn/test/alloc_guard.hpp"
#include "cairn/test/covariance_checks.hpp"
#include "cairn/vision/lens_models.hpp"

namespace cairn::integrity {
namespace {

TEST(NisWindow, ChiSquareQuantilesMatchTheTables) {
  // Abramowitz & Stegun Table 26.8 / NIST: χ²_0.95(10) = 18.307, χ²_0.99(100) = 135.807, χ²_0.999(100) = 149.449.
  EXPECT_NEAR(chi2_quantile(10, 0.95), 18.307, 0.01 * 18.307);
  EXPECT_NEAR(chi2_quantile(100, 0.99), 135.807, 0.002 * 135.807);
  EXPECT_NEAR(chi2_quantile(100, 0.999), 149.449, 0.002 * 149.449);
  EXPECT_NEAR(normal_quantile(0.975), 1.959964, 1e-5);
}

// NIS/dof of a consistent 2-row block is χ²(2)/2, i.e. exponential with mean 1.
double run_stream(NisWindow& w, double scale, int frames, std::uint32_t seed) {
  std::mt19937 rng(seed);
  std::exponential_distribution<double> nis(1.0);
  int inconsistent = 0;
  for (int f = 0; f < frames; ++f) {
    double sum = 0.0;
    for (int b = 0; b < 20; ++b) sum += scale * nis(rng);
    w.push(20, sum, 0);
    const NisVerdict v = w.verdict();
    inconsistent += v.decided && !v.consistent ? 1 : 0;
  }
  return static_cast<double>(inconsistent) / frames;
}

TEST(NisWindow, AConsistentFilterPassesAndAnOverconfidentOneFails) {
  NisWindowConfig c;
  c.window = 10;
  c.min_blocks = 100;
  c.confidence = 0.999;
  c.tolerance = 1.0;
  NisWindow w;
  ASSERT_TRUE(w.configure(c));
  // A consistent filter: ~0.1 % of the (overlapping) windows above the 99.9 % bound.
  EXPECT_LT(run_stream(w, 1.0, 20000, 1), 0.004);
  // Covariance 2x too small (NIS twice as large): nearly every window fails.
  w.clear();
  EXPECT_GT(run_stream(w, 2.0, 2000, 2), 0.99);
  // The default tolerance (2.5x the bound) passes a filter running 1.7x over and fails one 5x over.
  c.tolerance = NisWindowConfig{}.tolerance;
  c.confidence = NisWindowConfig{}.confidence;
  ASSERT_TRUE(w.configure(c));
  EXPECT_EQ(run_stream(w, 1.7, 5000, 3), 0.0);
  w.clear();
  EXPECT_GT(run_stream(w, 5.0, 2000, 4), 0.99);
}

TEST(NisWindow, GatedBlocksCountAgainstTheFilterAndTooFewBlocksDecideNothing) {
  NisWindowConfig c;
  c.window = 5;
  c.min_blocks = 30;
  NisWindow w;
  ASSERT_TRUE(w.configure(c));
  w.push(10, 10.0, 0);
  EXPECT_FALSE(w.verdict().decided);
  // Every block refused by the gate: a diverged filter the accepted NIS alone would never show.
  for (int i = 0; i < 5; ++i) w.push(0, 0.0, 20);
  const NisVerdict v = w.verdict();
  ASSERT_TRUE(v.decided);
  EXPECT_FALSE(v.consistent);
  EXPECT_EQ(v.blocks, 100u);
  EXPECT_NEAR(v.statistic, 2.0 * 4.605 * 100, 1e-9);
  NisWindowConfig bad = c;
  bad.window = kMaxNisWindow + 1;
  EXPECT_FALSE(w.configure(bad));
}

TEST(EpisodeLimiter, ALongOutageGivesOneEventASecondWithCountsThatAddUp) {
  EpisodeLimiter l(Duration::seconds(1));
  int reports = 0;
  std::uint64_t counted = 0;
  std::uint64_t ended_total = 0;
  int began = 0, ended = 0;
  // 10 s of one drop every 10 ms, then 3 s of quiet, checked every 20 ms.
  for (int k = 0; k <= 650; ++k) {
    const Timestamp t = Timestamp{k * 20'000'000LL};
    const std::uint64_t n = k < 500 ? 2 : 0;
    const EpisodeReport r = l.update(t, n);
    if (!r.due) continue;
    ++reports;
    counted += r.count;
    began += r.phase == EpisodePhase::kBegan ? 1 : 0;
    if (r.phase == EpisodePhase::kEnded) {
      ++ended;
      ended_total = r.total;
      EXPECT_NEAR(t.seconds_f(), 9.98 + 1.0, 0.03) << "the end comes one quiet interval after the last drop";
    }
  }
  EXPECT_EQ(began, 1);
  EXPECT_EQ(ended, 1);
  EXPECT_EQ(counted, 1000u);
  EXPECT_EQ(ended_total, 1000u);
  EXPECT_LE(reports, 12);  // began + one per second + ended
  EXPECT_GE(reports, 11);
}

TEST(EpisodeLimiter, AClearedConditionEndsAtOnceAndANewEpisodeBeginsAgain) {
  EpisodeLimiter l(Duration::seconds(1));
  EXPECT_EQ(l.update(Timestamp{0}, 3).phase, EpisodePhase::kBegan);
  EXPECT_FALSE(l.update(Timestamp{100'000'000}, 2).due);
  const EpisodeReport end = l.update(Timestamp{120'000'000}, 0, true);
  ASSERT_TRUE(end.due);
  EXPECT_EQ(end.phase, EpisodePhase::kEnded);
  EXPECT_EQ(end.count, 2u);
  EXPECT_EQ(end.total, 5u);
  const EpisodeReport again = l.update(Timestamp{200'000'000}, 1);
  EXPECT_TRUE(again.due);
  EXPECT_EQ(again.phase, EpisodePhase::kBegan);
  EXPECT_EQ(again.total, 1u);
}

// The value checks below do not depend on the clock: an invalid `now` skips the lead check.
constexpr Timestamp kNoClock = Timestamp::invalid();

TEST(InputGate, NonFiniteAndOutOfRangeGyroRatesAreRefusedAndCounted) {
  InputGate g;
  ASSERT_EQ(g.init(InputGateConfig{}, odometry::WheelGeometry{}), Status::kOk);
  odometry::GyroSample s;
  s.rate = {0.1, -0.2, 0.3};
  EXPECT_EQ(g.check(s, kNoClock), Status::kOk);
  s.rate[1] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(g.check(s, kNoClock), Status::kInvalidInput);
  s.rate[1] = -std::numeric_limits<double>::infinity();
  EXPECT_EQ(g.check(s, kNoClock), Status::kInvalidInput);
  s.rate[1] = 1e6;
  EXPECT_EQ(g.check(s, kNoClock), Status::kInvalidInput);
  s.rate[1] = -3.2;  // inside GYRO_RATES' ±3.2767 rad/s
  EXPECT_EQ(g.check(s, kNoClock), Status::kOk);
  EXPECT_EQ(g.counters().gyro_non_finite, 2u);
  EXPECT_EQ(g.counters().gyro_out_of_range, 1u);
  EXPECT_EQ(g.counters().rejected(), 3u);
}

odometry::WheelSample wheel(long long ms, std::int64_t left, std::int64_t right, bool first = false) {
  odometry::WheelSample w;
  w.time = Timestamp{ms * 1'000'000LL};
  w.left_ticks = left;
  w.right_ticks = right;
  w.first = first;
  return w;
}

TEST(InputGate, AWheelSpikeIsRefusedAndAPersistentStepStartsANewSequence) {
  InputGateConfig c;
  c.rebase_after = 3;
  InputGate g;
  ASSERT_EQ(g.init(c, odometry::WheelGeometry{}), Status::kOk);
  // 0.15 m wheels, 4096 ticks: 0.5 m/s is 21.7 ticks per 10 ms; 5 m/s is 217.
  odometry::WheelSample s = wheel(0, 0, 0, true);
  EXPECT_EQ(g.check(s, kNoClock), Status::kOk);
  s = wheel(10, 22, 22);
  EXPECT_EQ(g.check(s, kNoClock), Status::kOk);
  s = wheel(20, 22 + (1 << 22), 44);  // one spike on the left wheel
  EXPECT_EQ(g.check(s, kNoClock), Status::kInvalidInput);
  s = wheel(30, 66, 66);  // compared with the last accepted sample (10 ms): 44 ticks in 20 ms
  EXPECT_EQ(g.check(s, kNoClock), Status::kOk);
  EXPECT_FALSE(s.first);
  // A step the totals keep: refused rebase_after - 1 times, then passed on as a new sequence.
  for (int k = 0; k < 2; ++k) {
    s = wheel(40 + 10 * k, 88 + 22 * k + 100000, 88 + 22 * k + 100000);
    EXPECT_EQ(g.check(s, kNoClock), Status::kInvalidInput) << k;
  }
  s = wheel(60, 132 + 100000, 132 + 100000);
  EXPECT_EQ(g.check(s, kNoClock), Status::kOk);
  EXPECT_TRUE(s.first);
  s = wheel(70, 154 + 100000, 154 + 100000);
  EXPECT_EQ(g.check(s, kNoClock), Status::kOk);
  EXPECT_FALSE(s.first);
  EXPECT_EQ(g.counters().wheel_out_of_range, 3u);
  EXPECT_EQ(g.counters().wheel_rebased, 1u);
}

odometry::WheelSample wheel_at(long long ms, std::int64_t ticks, bool first = false) {
  return wheel(ms, ticks, ticks, first);
}
Timestamp ms_time(long long ms) { return Timestamp{ms * 1'000'000LL}; }

TEST(InputGate, ASampleStampedAheadOfTheClockIsRefusedAndTheNextGoodOneIsComparedWithTheLastGoodOne) {
  InputGate g;
  ASSERT_EQ(g.init(InputGateConfig{}, odometry::WheelGeometry{}), Status::kOk);  // 2 ms ahead at most
  odometry::GyroSample r;
  r.time = ms_time(100);
  EXPECT_EQ(g.check(r, ms_time(100)), Status::kOk);
  r.time = ms_time(105);
  EXPECT_EQ(g.check(r, ms_time(103)), Status::kOk) << "within the tolerance of the clock";
  r.time = ms_time(260);
  EXPECT_EQ(g.check(r, ms_time(110)), Status::kStale) << "150 ms ahead of the clock";
  // 43 ticks per 10 ms is 0.99 m/s on 0.15 m wheels with 4096 ticks.
  odometry::WheelSample s = wheel_at(100, 0, true);
  EXPECT_EQ(g.check(s, ms_time(100)), Status::kOk);
  for (int k = 1; k <= 3; ++k) {
    s = wheel_at(110 + 10 * k + 150, 43 * k);  // the same drive stamped 150 ms late in the future
    EXPECT_EQ(g.check(s, ms_time(110 + 10 * k)), Status::kStale) << k;
  }
  s = wheel_at(150, 43 * 5);  // the real times again: compared with the sample at 100 ms, 1 m/s
  EXPECT_EQ(g.check(s, ms_time(150)), Status::kOk);
  EXPECT_FALSE(s.first);
  EXPECT_EQ(g.counters().time_ahead, 4u);
  EXPECT_EQ(g.counters().time_behind, 0u);
  EXPECT_EQ(g.counters().wheel_out_of_range, 0u);
  EXPECT_EQ(g.counters().rejected(), 4u);
}

TEST(InputGate, ASampleOlderThanItsStreamsNewestIsRefusedByDefaultAndADuplicateTimeIsLeftToTheTracker) {
  InputGate g;
  ASSERT_EQ(g.init(InputGateConfig{}, odometry::WheelGeometry{}), Status::kOk);
  const Timestamp now = ms_time(100'000);
  odometry::WheelSample s = wheel_at(1000, 0, true);
  ASSERT_EQ(g.check(s, now), Status::kOk);
  s = wheel_at(1010, 43);
  ASSERT_EQ(g.check(s, now), Status::kOk);
  s = wheel_at(1005, 21);
  EXPECT_EQ(g.check(s, now), Status::kStale) << "5 ms out of order";
  s = wheel_at(1010, 43);
  EXPECT_EQ(g.check(s, now), Status::kOk) << "the same time: the tracker counts the duplicate";
  s = wheel_at(1020, 86);
  EXPECT_EQ(g.check(s, now), Status::kOk);
  EXPECT_TRUE(s.first) << "after times went back, the next newer sample opens a new sequence";
  odometry::GyroSample r;
  r.time = ms_time(1010);
  EXPECT_EQ(g.check(r, now), Status::kOk);
  r.time = ms_time(1005);
  EXPECT_EQ(g.check(r, now), Status::kStale);
  EXPECT_EQ(g.counters().time_behind, 2u);
}

TEST(InputGate, WithAReorderToleranceAReorderedSamplePassesAJumpBeyondItDoesNotAndTheOvertakingOneStartsASequence) {
  InputGateConfig c;
  c.max_reorder_s = 0.02;
  InputGate g;
  ASSERT_EQ(g.init(c, odometry::WheelGeometry{}), Status::kOk);
  const Timestamp now = ms_time(100'000);  // the clock is not what this is about
  odometry::WheelSample s = wheel_at(1000, 0, true);
  ASSERT_EQ(g.check(s, now), Status::kOk);
  for (int k = 1; k <= 4; ++k) {
    s = wheel_at(1000 + 10 * k, 43 * k);
    ASSERT_EQ(g.check(s, now), Status::kOk);
  }
  // A frame reordered on the way (10 ms late) passes, and is no reference: the next one is compared with 1040.
  s = wheel_at(1030, 129);
  EXPECT_EQ(g.check(s, now), Status::kOk);
  EXPECT_FALSE(s.first);
  s = wheel_at(1030, 129 + 400);
  EXPECT_EQ(g.check(s, now), Status::kInvalidInput) << "a late sample is compared too (over |dt|)";
  // From 1050 ms the frames are stamped 40 ms early: the first is 30 ms behind the newest sample, refused; the
  // ones within 20 ms look reordered and pass; the first one newer than 1040 carries 50 ms of ticks over 10 ms.
  s = wheel_at(1010, 43 * 5);
  EXPECT_EQ(g.check(s, now), Status::kStale);
  for (int k = 6; k <= 8; ++k) {
    s = wheel_at(1000 + 10 * k - 40, 43 * k);
    EXPECT_EQ(g.check(s, now), Status::kOk) << k;
    EXPECT_FALSE(s.first) << k;
  }
  s = wheel_at(1050, 43 * 9);
  EXPECT_EQ(g.check(s, now), Status::kOk);
  EXPECT_TRUE(s.first) << "the interval it closes would carry the whole jump";
  EXPECT_EQ(s.left_delta, 0);
  s = wheel_at(1060, 43 * 10);
  EXPECT_EQ(g.check(s, now), Status::kOk);
  EXPECT_FALSE(s.first);
  // The gyro stream has its own newest time.
  odometry::GyroSample r;
  r.time = ms_time(1060);
  EXPECT_EQ(g.check(r, now), Status::kOk);
  r.time = ms_time(1030);
  EXPECT_EQ(g.check(r, now), Status::kStale);
  EXPECT_EQ(g.counters().time_behind, 2u);
  EXPECT_EQ(g.counters().time_ahead, 0u);
  EXPECT_EQ(g.counters().wheel_out_of_range, 1u);
  EXPECT_EQ(g.counters().wheel_rebased, 0u);
}

TEST(InputGate, NegativeTimeTolerancesAreAConfigurationError) {
  InputGate g;
  InputGateConfig c;
  c.max_time_ahead_s = -0.001;
  EXPECT_EQ(g.init(c, odometry::WheelGeometry{}), Status::kConfig);
  c = InputGateConfig{};
  c.max_reorder_s = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(g.init(c, odometry::WheelGeometry{}), Status::kConfig);
}

// cairn-fsw's CAN task and estimate task on one timeline, as drivers/fault's `time_jumps` breaks them: every 10-ms
// minor frame the frames the bus has received so far (100 Hz wheels at a constant speed, 200 Hz gyro, ±0.2 ms
// of jitter) have their times shifted inside the jump's window, go through the gate into the tracker, and every
// other frame the inputs up to the clock minus the fusion horizon are taken.
struct JumpDrive {
  double max_speed = 0.0;      // highest forward speed handed out with valid wheels
  double distance = 0.0;       // integrated over the pieces with valid wheels
  double true_distance = 0.0;  // over the same time
  InputGateCounters gate{};
};

JumpDrive drive_through_a_jump(double speed, double jump_start_s, double jump_s, double offset_s) {
  const odometry::WheelGeometry geometry{};
  const double ticks_per_metre = geometry.ticks_per_revolution / (2.0 * std::numbers::pi * geometry.wheel_radius_m);
  InputGate gate;
  EXPECT_EQ(gate.init(InputGateConfig{}, geometry), Status::kOk);
  odometry::OdometryTracker tracker;
  odometry::OdometryTrackerConfig tc;
  tc.wheels = geometry;
  EXPECT_EQ(tracker.init(tc), Status::kOk);
  const Duration horizon = tc.fusion_horizon;
  const Timestamp start = ms_time(1000);
  tracker.reset(start);
  const auto jitter_us = [](int k) { return static_cast<std::int64_t>((k * 7919) % 401) - 200; };
  const Duration offset = Duration::from_seconds(offset_s);
  const auto stamp = [&](Timestamp real) {
    const double t = (real - start).seconds_f();
    return t >= jump_start_s && t < jump_start_s + jump_s ? real + offset : real;
  };
  JumpDrive out;
  int next_wheel = 0, next_gyro = 0;
  const int frames = 400;  // 4 s
  for (int m = 1; m <= frames; ++m) {
    const Timestamp now = start + Duration::milliseconds(10 * m);
    for (;;) {
      const Timestamp tw =
          start + Duration::milliseconds(10 * next_wheel) + Duration::microseconds(jitter_us(next_wheel));
      if (tw > now) break;
      odometry::WheelSample w;
      w.time = stamp(tw);
      w.left_ticks = w.right_ticks = std::llround(speed * (tw - start).seconds_f() * ticks_per_metre);
      w.first = next_wheel == 0;
      if (ok(gate.check(w, now))) (void)tracker.push(w);
      ++next_wheel;
    }
    for (;;) {
      const Timestamp tg = start + Duration::microseconds(5000 * next_gyro + jitter_us(next_gyro + 1));
      if (tg > now) break;
      odometry::GyroSample r;
      r.time = stamp(tg);
      if (ok(gate.check(r, now))) (void)tracker.push(r);
      ++next_gyro;
    }
    if (m % 2 == 1) continue;
    estimation::RoverInput u;
    Timestamp end;
    Timestamp from = tracker.cursor();
    for (int i = 0; i < 64 && ok(tracker.next_input(now - horizon, u, end)); ++i) {
      const double dt = (end - from).seconds_f();
      out.true_distance += speed * dt;
      if (u.wheels_valid) {
        out.max_speed = std::max(out.max_speed, u.forward_speed);
        out.distance += u.forward_speed * dt;
      }
      from = end;
    }
  }
  out.gate = gate.counters();
  return out;
}

// INT-10: the mechanism of the speed spike after a CAN time jump, and its fix. Several placements and both
// directions; a jump shorter than the horizon and one longer.
TEST(InputGate, ACanTimeJumpGivesNoSpeedSpikeAndIsCountedAsATimeFault) {
  struct Case {
    double start, length, offset;
  };
  for (const Case c : {Case{1.0, 0.3, 0.15}, Case{1.23, 0.3, 0.15}, Case{1.0, 0.5, 0.4}, Case{1.0, 0.3, -0.2},
                       Case{1.47, 0.3, -0.04}, Case{1.0, 0.2, -0.05}}) {
    const double speed = 1.0;
    const JumpDrive d = drive_through_a_jump(speed, c.start, c.length, c.offset);
    SCOPED_TRACE(::testing::Message() << "jump at " << c.start << " s for " << c.length << " s by " << c.offset
                                      << " s: max speed " << d.max_speed << ", distance " << d.distance << " of "
                                      << d.true_distance);
    // With the time checks off (both tolerances 1 h), the same drives hand out up to 1700 m/s: shifted and real
    // samples interleave µs apart in the tracker, and the distance is counted twice.
    EXPECT_LT(d.max_speed, 1.1 * speed);
    EXPECT_GT(d.gate.time_faults(), 0u);
    EXPECT_EQ(d.gate.wheel_out_of_range, 0u) << "a time fault is not a value fault";
    EXPECT_EQ(d.gate.wheel_rebased, 0u);
    // What the wheels could not say (the jump's window and the timeout after it) is lost, never doubled.
    EXPECT_LT(d.distance, d.true_distance + 0.02);
    EXPECT_GT(d.distance, d.true_distance - speed * (c.length + 0.1));
  }
}

// ---- the monitor on a real estimator ---------------------------------------------------------------------

class MonitorTest : public ::testing::Test {
 protected:
  void SetUp() override {
    vision::LensParams lp;
    lp.kind = vision::LensKind::kPinholeRadTan;
    lp.width = 640;
    lp.height = 480;
    lp.fx = lp.fy = 400;
    lp.cx = 319.5;
    lp.cy = 239.5;
    ASSERT_EQ(vision::make_lens(lp, lens_), Status::kOk);
    slam::RoverSlamConfig c;
    c.estimator.capacity = 64;
    c.vision_enabled = false;
    slam_ = std::make_unique<slam::RoverSlam>();
    ASSERT_EQ(slam_->init(c, *lens_.get(), PointQuaternion{}), Status::kOk);
    ASSERT_TRUE(monitor_.configure(config_, slam_->config().noise));
    ASSERT_EQ(slam_->predict_to(Timestamp{0}, estimation::RoverInput{}), Status::kOk);
    monitor_.start(slam_->estimator(), Timestamp{0});
  }
  // Upsets are written behind the pipeline's back, as a memory fault would be: no flight call writes the state.
  estimation::Estimator& writable() { return const_cast<estimation::Estimator&>(slam_->estimator()); }
  // The reset as the fusion loop applies it: the monitor plans, the pipeline restarts, the monitor is told.
  Status apply_reset(Divergence d) {
    const integrity::ResetPlan plan = monitor_.plan_reset(slam_->estimator(), d);
    const Status s = slam_->restart(plan.from_state ? plan.x.data() : nullptr, estimation::view(plan.p));
    monitor_.reset_applied(slam_->estimator(), t_);
    return s;
  }
  // Drives straight at 0.5 m/s (wheels and gyro) for `seconds`, 10 ms pieces, a check every 20 ms; returns the
  // first divergence found (and does not reset).
  Divergence drive(double seconds) {
    estimation::RoverInput u;
    u.forward_speed = 0.5;
    u.wheels_valid = true;
    u.gyro_valid = true;
    const int steps = static_cast<int>(std::lround(seconds * 100));
    Divergence first = Divergence::kNone;
    for (int k = 0; k < steps; ++k) {
      t_ += Duration::milliseconds(10);
      (void)slam_->predict_to(t_, u);
      monitor_.observe_input(t_, u);
      if (k % 2 == 1) {
        const Divergence d = monitor_.check(slam_->estimator(), t_);
        if (first == Divergence::kNone) first = d;
      }
    }
    return first;
  }
  double x() const { return slam_->estimator().state().mean_data()[0]; }

  vision::LensStorage lens_;
  std::unique_ptr<slam::RoverSlam> slam_;
  IntegrityConfig config_{};
  IntegrityMonitor monitor_;
  Timestamp t_{0};
};

TEST_F(MonitorTest, AnImpossibleSpeedIsResetToTheGoodPoseMovedOnByTheOdometry) {
  EXPECT_EQ(drive(10.0), Divergence::kNone);
  ASSERT_TRUE(monitor_.has_good_snapshot());
  const double x_before = x();
  EXPECT_NEAR(x_before, 5.0, 1e-6);  // 10 s at 0.5 m/s, odometry only
  const double pxx_before = slam_->estimator().state().cov(0, 0);
  // An upset: the velocity jumps to 60 m/s (and the position with it).
  writable().mutable_state().mean_data()[estimation::robot::kVelocity] = 60.0;
  writable().mutable_state().mean_data()[0] += 3.0;
  const Divergence d = monitor_.check(slam_->estimator(), t_);
  ASSERT_EQ(d, Divergence::kSpeedBound);
  ASSERT_TRUE(monitor_.reset_due(d, t_));
  ASSERT_EQ(apply_reset(d), Status::kOk);
  // Back where the odometry says the rover is, with the covariance inflated, and the map gone.
  EXPECT_NEAR(x(), x_before, 1e-6);
  EXPECT_NEAR(slam_->estimator().state().mean_data()[estimation::robot::kVelocity], 0.5, 1e-6);
  EXPECT_GE(slam_->estimator().state().cov(0, 0), 10.0 * pxx_before * 0.99);
  EXPECT_GE(slam_->estimator().state().cov(0, 0), 0.1 * 0.1 * 0.999);  // the reset's minimum position σ
  EXPECT_EQ(slam_->estimator().state().dim(), estimation::kRoverDim);
  EXPECT_EQ(monitor_.counters().resets, 1u);
  EXPECT_EQ(monitor_.counters().by_reason[static_cast<std::size_t>(Divergence::kSpeedBound)], 1u);
  // And it carries on: 2 s later it is 1 m further, with every check passing.
  EXPECT_EQ(drive(2.0), Divergence::kNone);
  EXPECT_NEAR(x(), x_before + 1.0, 1e-6);
}

TEST_F(MonitorTest, TheEstimatorsOwnSafeResetToTheStartIsUndone) {
  EXPECT_EQ(drive(6.0), Divergence::kNone);
  // A NaN in the mean: the estimator's next prediction faults and restarts from its configured start (x = 0).
  writable().mutable_state().mean_data()[1] = std::numeric_limits<double>::quiet_NaN();
  estimation::RoverInput u;
  u.forward_speed = 0.5;
  u.wheels_valid = u.gyro_valid = true;
  t_ += Duration::milliseconds(10);
  (void)slam_->predict_to(t_, u);
  monitor_.observe_input(t_, u);
  ASSERT_EQ(slam_->estimator().health().faults, 1u);
  EXPECT_NEAR(x(), 0.0, 1e-9);
  const Divergence d = monitor_.check(slam_->estimator(), t_);
  ASSERT_EQ(d, Divergence::kEstimatorFault);
  ASSERT_TRUE(monitor_.reset_due(d, t_));
  ASSERT_EQ(apply_reset(d), Status::kOk);
  EXPECT_NEAR(x(), 3.005, 1e-6);  // 6.01 s at 0.5 m/s
  EXPECT_FALSE(slam_->estimator().health().fault_latched);
}

TEST_F(MonitorTest, NonFiniteAndIndefiniteCovariancesAndABadQuaternionAreDivergences) {
  EXPECT_EQ(drive(1.0), Divergence::kNone);
  estimation::EkfState& s = writable().mutable_state();
  const double p01 = s.cov(0, 1);
  s.set_cov(0, 1, std::numeric_limits<double>::infinity());
  EXPECT_EQ(monitor_.check(slam_->estimator(), t_), Divergence::kNotFinite);
  // A correlation beyond 1: the 2x2 minor is negative, the matrix indefinite.
  s.set_cov(0, 1, 3.0 * std::sqrt(s.cov(0, 0) * s.cov(1, 1)));
  EXPECT_EQ(monitor_.check(slam_->estimator(), t_), Divergence::kCovarianceNotPsd);
  s.set_cov(0, 1, p01);
  s.mean_data()[estimation::robot::kQuaternion] *= 1.1;
  EXPECT_EQ(monitor_.check(slam_->estimator(), t_), Divergence::kQuaternionNorm);
  s.mean_data()[estimation::robot::kQuaternion] /= 1.1;
  s.mean_data()[0] = 2e4;
  EXPECT_EQ(monitor_.check(slam_->estimator(), t_), Divergence::kPositionBound);
  // One episode: the divergence is counted once however many checks see it.
  EXPECT_EQ(monitor_.counters().divergences, 1u);
}

TEST_F(MonitorTest, ACovarianceTheEstimatorHadToRepairIsADivergenceEvenThoughItIsPositiveNow) {
  EXPECT_EQ(drive(1.0), Divergence::kNone);
  // x, y and v_x correlated 0.9, 0.9, −0.9: every 2×2 minor is fine, the three together are indefinite.
  test::inject_indefinite_triple(writable().mutable_state(), 0, 1, estimation::robot::kVelocity);
  writable().audit_covariance();  // as end_frame() does
  ASSERT_EQ(slam_->estimator().health().covariance_repairs, 1u);
  // The robot block passes every check of its own now; the repair itself is what the monitor acts on.
  EXPECT_EQ(monitor_.check(slam_->estimator(), t_), Divergence::kCovarianceNotPsd);
  EXPECT_TRUE(monitor_.reset_due(Divergence::kCovarianceNotPsd, t_));
  ASSERT_EQ(apply_reset(Divergence::kCovarianceNotPsd), Status::kOk);
  EXPECT_EQ(drive(1.0), Divergence::kNone);
  EXPECT_EQ(monitor_.counters().by_reason[static_cast<std::size_t>(Divergence::kCovarianceNotPsd)], 1u);
}

TEST_F(MonitorTest, ReportOnlyFlagsWithoutTouchingTheState) {
  config_.policy = ResetPolicy::kReportOnly;
  ASSERT_TRUE(monitor_.configure(config_, slam_->config().noise));
  monitor_.start(slam_->estimator(), t_);
  EXPECT_EQ(drive(2.0), Divergence::kNone);
  writable().mutable_state().mean_data()[estimation::robot::kVelocity] = 60.0;
  const Divergence d = monitor_.check(slam_->estimator(), t_);
  EXPECT_EQ(d, Divergence::kSpeedBound);
  EXPECT_FALSE(monitor_.reset_due(d, t_));
  EXPECT_TRUE(monitor_.status().diverged);
  EXPECT_EQ(slam_->estimator().state().mean_data()[estimation::robot::kVelocity], 60.0);
}

TEST_F(MonitorTest, DeadReckoningPolicySuspendsVisionAfterAResetAndResetsAreSpacedOut) {
  config_.policy = ResetPolicy::kDeadReckoning;
  config_.dead_reckoning_s = 3.0;
  ASSERT_TRUE(monitor_.configure(config_, slam_->config().noise));
  monitor_.start(slam_->estimator(), t_);
  EXPECT_EQ(drive(3.0), Divergence::kNone);
  EXPECT_FALSE(monitor_.vision_suspended(t_));
  writable().mutable_state().mean_data()[estimation::robot::kVelocity] = 60.0;
  Divergence d = monitor_.check(slam_->estimator(), t_);
  ASSERT_TRUE(monitor_.reset_due(d, t_));
  ASSERT_EQ(apply_reset(d), Status::kOk);
  EXPECT_TRUE(monitor_.vision_suspended(t_ + Duration::milliseconds(2900)));
  EXPECT_FALSE(monitor_.vision_suspended(t_ + Duration::milliseconds(3100)));
  // A second divergence within min_reset_interval_s is reported, not reset.
  writable().mutable_state().mean_data()[estimation::robot::kVelocity] = 60.0;
  d = monitor_.check(slam_->estimator(), t_ + Duration::milliseconds(500));
  EXPECT_EQ(d, Divergence::kSpeedBound);
  EXPECT_FALSE(monitor_.reset_due(d, t_ + Duration::milliseconds(500)));
  EXPECT_TRUE(monitor_.reset_due(d, t_ + Duration::milliseconds(2500)));
}

TEST_F(MonitorTest, ChecksPropagationAndResetsTouchNoHeap) {
  EXPECT_EQ(drive(2.0), Divergence::kNone);  // warm: the first snapshot
  EXPECT_NO_HEAP({
    for (int r = 0; r < 5; ++r) {
      (void)drive(3.0);
      writable().mutable_state().mean_data()[estimation::robot::kVelocity] = 60.0;
      const Divergence d = monitor_.check(slam_->estimator(), t_);
      if (monitor_.reset_due(d, t_)) (void)apply_reset(d);
    }
  });
  EXPECT_EQ(monitor_.counters().resets, 5u);
  EXPECT_GT(monitor_.counters().full_checks, 10u);
}

}  // namespace
}  // namespace cairn::integrity
