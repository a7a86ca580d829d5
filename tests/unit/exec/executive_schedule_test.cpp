// The schedule table: divisors, offsets, order, configuration checks (requirements EXEC-01..04).
#include <gtest/gtest.h>

#include <array>
#include <cstring>
#include <string>
#include <vector>

#include "cairn/exec/executive.hpp"
#include "fakes.hpp"

namespace cairn::exec {
namespace {

using test::FakeClock;
using test::RecordingTask;

ExecutiveConfig config_10ms(std::uint32_t minor_frames_per_major) {
  ExecutiveConfig c;
  c.minor_frame = Duration::milliseconds(10);
  c.minor_frames_per_major = minor_frames_per_major;
  return c;
}

TEST(ExecutiveSchedule, EachTaskRunsExactlyInTheFramesItsDivisorAndOffsetSelect) {
  FakeClock clock;
  Executive exec(clock);
  ASSERT_EQ(exec.configure(config_10ms(12)), Status::kOk);
  struct Row {
    std::uint32_t divisor, offset;
  };
  const std::array<Row, 6> table{{{1, 0}, {2, 1}, {3, 2}, {4, 3}, {6, 0}, {12, 11}}};
  std::vector<RecordingTask> tasks;
  tasks.reserve(table.size());
  for (std::size_t i = 0; i < table.size(); ++i) {
    tasks.emplace_back(clock, Duration::microseconds(100));
    TaskSpec spec;
    spec.name = "t";
    spec.divisor = table[i].divisor;
    spec.offset = table[i].offset;
    spec.budget = Duration::milliseconds(1);
    spec.order = static_cast<int>(i);
    ASSERT_EQ(exec.add_task(spec, tasks[i]), Status::kOk) << exec.last_error();
  }
  ASSERT_EQ(exec.start(), Status::kOk) << exec.last_error();
  constexpr std::uint64_t kMajors = 3;
  ASSERT_EQ(exec.run_for(12 * kMajors), Status::kOk);

  for (std::size_t i = 0; i < table.size(); ++i) {
    std::vector<std::uint64_t> expected;
    for (std::uint64_t tick = 0; tick < 12 * kMajors; ++tick) {
      if (tick % table[i].divisor == table[i].offset) expected.push_back(tick);
    }
    std::vector<std::uint64_t> actual;
    for (const auto& r : tasks[i].runs) actual.push_back(r.tick);
    EXPECT_EQ(actual, expected) << "divisor " << table[i].divisor << " offset " << table[i].offset;
    EXPECT_EQ(exec.health().tasks[i].runs, 12 * kMajors / table[i].divisor);
  }
  EXPECT_EQ(exec.health().frames, 12 * kMajors);
  EXPECT_EQ(exec.health().major_frames, kMajors);
}

TEST(ExecutiveSchedule, TasksOfOneFrameRunInAscendingOrderWithTiesInInsertionOrder) {
  FakeClock clock;
  Executive exec(clock);
  ASSERT_EQ(exec.configure(config_10ms(1)), Status::kOk);
  std::vector<int> log;
  log.reserve(64);
  const std::array<int, 4> orders{30, 10, 20, 10};
  std::vector<RecordingTask> tasks;
  tasks.reserve(orders.size());
  const std::array<const char*, 4> names{"c", "a", "b", "a2"};
  for (std::size_t i = 0; i < orders.size(); ++i) {
    tasks.emplace_back(clock, Duration::microseconds(10));
    tasks[i].id = static_cast<int>(i);
    tasks[i].order_log = &log;
    TaskSpec spec;
    spec.name = names[i];
    spec.budget = Duration::milliseconds(1);
    spec.order = orders[i];
    ASSERT_EQ(exec.add_task(spec, tasks[i]), Status::kOk);
  }
  ASSERT_EQ(exec.start(), Status::kOk);
  ASSERT_EQ(exec.step(), Status::kOk);
  EXPECT_EQ(log, (std::vector<int>{1, 3, 2, 0}));
  // Health records follow execution order, with the names the tasks were registered under.
  EXPECT_STREQ(exec.health().tasks[0].name.data(), "a");
  EXPECT_STREQ(exec.health().tasks[1].name.data(), "a2");
  EXPECT_STREQ(exec.health().tasks[2].name.data(), "b");
  EXPECT_STREQ(exec.health().tasks[3].name.data(), "c");
}

TEST(ExecutiveSchedule, RejectsAnOffsetNotBelowItsDivisor) {
  FakeClock clock;
  Executive exec(clock);
  ASSERT_EQ(exec.configure(config_10ms(4)), Status::kOk);
  RecordingTask task(clock, {});
  TaskSpec spec;
  spec.name = "vision";
  spec.divisor = 2;
  spec.offset = 2;
  spec.budget = Duration::milliseconds(1);
  EXPECT_EQ(exec.add_task(spec, task), Status::kConfig);
  EXPECT_NE(std::string(exec.last_error()).find("vision"), std::string::npos) << exec.last_error();
  EXPECT_NE(std::string(exec.last_error()).find("offset"), std::string::npos) << exec.last_error();
}

TEST(ExecutiveSchedule, RejectsADivisorThatDoesNotDivideTheMajorFrame) {
  FakeClock clock;
  Executive exec(clock);
  ASSERT_EQ(exec.configure(config_10ms(10)), Status::kOk);
  RecordingTask task(clock, {});
  TaskSpec spec;
  spec.name = "health";
  spec.divisor = 3;
  spec.budget = Duration::milliseconds(1);
  EXPECT_EQ(exec.add_task(spec, task), Status::kConfig);
  EXPECT_NE(std::string(exec.last_error()).find("divide"), std::string::npos) << exec.last_error();
}

TEST(ExecutiveSchedule, RejectsZeroBudgetZeroFrameAndAFullTable) {
  FakeClock clock;
  Executive exec(clock);
  ExecutiveConfig bad = config_10ms(10);
  bad.minor_frame = Duration{};
  EXPECT_EQ(exec.configure(bad), Status::kConfig);
  bad = config_10ms(0);
  EXPECT_EQ(exec.configure(bad), Status::kConfig);
  ASSERT_EQ(exec.configure(config_10ms(10)), Status::kOk);
  RecordingTask task(clock, {});
  TaskSpec spec;
  spec.name = "t";
  spec.budget = Duration{};
  EXPECT_EQ(exec.add_task(spec, task), Status::kConfig);
  spec.budget = Duration::microseconds(100);
  for (std::size_t i = 0; i < kMaxTasks; ++i) ASSERT_EQ(exec.add_task(spec, task), Status::kOk);
  EXPECT_EQ(exec.add_task(spec, task), Status::kConfig);
  EXPECT_NE(std::string(exec.last_error()).find("full"), std::string::npos) << exec.last_error();
}

TEST(ExecutiveSchedule, StartRejectsAFrameWhoseBudgetsExceedTheMinorFrame) {
  FakeClock clock;
  Executive exec(clock);
  ASSERT_EQ(exec.configure(config_10ms(4)), Status::kOk);
  RecordingTask a(clock, {}), b(clock, {});
  TaskSpec spec;
  spec.name = "a";
  spec.budget = Duration::milliseconds(6);
  spec.divisor = 2;
  spec.offset = 1;
  ASSERT_EQ(exec.add_task(spec, a), Status::kOk);
  spec.name = "b";
  spec.divisor = 4;
  spec.offset = 3;
  ASSERT_EQ(exec.add_task(spec, b), Status::kOk);
  EXPECT_EQ(exec.start(), Status::kConfig);
  EXPECT_NE(std::string(exec.last_error()).find("minor frame 3"), std::string::npos) << exec.last_error();
  EXPECT_EQ(exec.step(), Status::kConfig);  // not started
}

TEST(ExecutiveSchedule, HeartbeatEnabledWithoutAGpioIsAConfigurationError) {
  FakeClock clock;
  Executive exec(clock, nullptr);
  ExecutiveConfig c = config_10ms(10);
  c.heartbeat_enabled = true;
  EXPECT_EQ(exec.configure(c), Status::kConfig);
  EXPECT_NE(std::string(exec.last_error()).find("heartbeat"), std::string::npos);
}

TEST(ExecutiveSchedule, DueCountAgreesWithEnumeration) {
  for (std::uint32_t divisor = 1; divisor <= 7; ++divisor) {
    for (std::uint32_t offset = 0; offset < divisor; ++offset) {
      for (std::uint64_t first = 0; first < 20; ++first) {
        for (std::uint64_t count = 0; count < 25; ++count) {
          std::uint64_t expected = 0;
          for (std::uint64_t t = first; t < first + count; ++t) expected += (t % divisor == offset) ? 1 : 0;
          ASSERT_EQ(due_count(first, count, divisor, offset), expected)
              << "divisor " << divisor << " offset " << offset << " first " << first << " count " << count;
        }
      }
    }
  }
}

}  // namespace
}  // namespace cairn::exec
