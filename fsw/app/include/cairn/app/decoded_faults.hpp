#pragma once
// Fault injection into DECODED odometry values (cairn-fsw --faults, section `decoded`; APP-22): NaN,
// infinity and huge values where no CAN frame can carry them (the bus carries integers), as a corrupted decode,
// a wrong DBC scale or a memory upset would produce them. It sits in the can_rx task between the decoder and the
// plausibility gate (fsw/integrity InputGate), which must refuse and count every one of them. Tests and bench
// runs only: a rover flies without a fault plan. No heap; seeded, so a faulty run repeats exactly.
#include <array>
#include <cstdint>
#include <limits>

#include "cairn/core/time.hpp"
#include "cairn/fault/fault_plan.hpp"
#include "cairn/odometry/rover_samples.hpp"

namespace cairn::app {

struct DecodedFaultPlan {
  std::uint64_t seed = 3;
  // Where the probabilities apply, seconds from the run's start; all unused: the whole run.
  std::array<fault::Window, fault::kMaxWindows> windows{};
  double gyro_nan = 0.0;     // per gyro sample: one axis becomes NaN
  double gyro_inf = 0.0;     // one axis becomes +infinity
  double gyro_huge = 0.0;    // one axis becomes 1e6 rad/s
  double wheel_huge = 0.0;   // per wheel sample: both tick totals jump by 2^22 (≈ 1 km of a 0.15 m wheel)
};

struct DecodedFaultCounters {
  std::uint64_t gyro_nan = 0;
  std::uint64_t gyro_inf = 0;
  std::uint64_t gyro_huge = 0;
  std::uint64_t wheel_huge = 0;
  [[nodiscard]] std::uint64_t total() const noexcept { return gyro_nan + gyro_inf + gyro_huge + wheel_huge; }
};

inline constexpr double kHugeGyroRate = 1.0e6;
inline constexpr std::int64_t kHugeTickJump = std::int64_t{1} << 22;

class DecodedFaultInjector {
 public:
  void init(const DecodedFaultPlan& plan, Timestamp origin) noexcept {
    plan_ = plan;
    random_ = fault::FaultRandom(plan.seed);
    timeline_.set_origin(origin);
    counters_ = {};
  }
  void apply(odometry::RoverSample& s) noexcept {
    const Timestamp t = s.kind == odometry::SampleKind::kWheel ? s.wheel.time : s.gyro.time;
    if (!active(timeline_.seconds(t))) return;
    if (s.kind == odometry::SampleKind::kGyro) {
      const auto axis = static_cast<std::size_t>(counters_.total() % 3);
      if (random_.chance(plan_.gyro_nan)) {
        s.gyro.rate[axis] = std::numeric_limits<double>::quiet_NaN();
        ++counters_.gyro_nan;
      } else if (random_.chance(plan_.gyro_inf)) {
        s.gyro.rate[axis] = std::numeric_limits<double>::infinity();
        ++counters_.gyro_inf;
      } else if (random_.chance(plan_.gyro_huge)) {
        s.gyro.rate[axis] = kHugeGyroRate;
        ++counters_.gyro_huge;
      }
    } else if (s.kind == odometry::SampleKind::kWheel && random_.chance(plan_.wheel_huge)) {
      s.wheel.left_ticks += kHugeTickJump;
      s.wheel.right_ticks += kHugeTickJump;
      s.wheel.left_delta += static_cast<std::int32_t>(kHugeTickJump);
      s.wheel.right_delta += static_cast<std::int32_t>(kHugeTickJump);
      ++counters_.wheel_huge;
    }
  }
  [[nodiscard]] const DecodedFaultCounters& counters() const noexcept { return counters_; }

 private:
  [[nodiscard]] bool active(double t) const noexcept {
    bool any = false;
    for (const fault::Window& w : plan_.windows) any = any || w.duration_s > 0.0;
    return !any || fault::inside_any(plan_.windows, t);
  }
  DecodedFaultPlan plan_{};
  fault::FaultRandom random_{};
  fault::FaultTimeline timeline_{};
  DecodedFaultCounters counters_{};
};

}  // namespace cairn::app
