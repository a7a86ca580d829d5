// Real-time setup (requirements EXEC-13..14). Steps that change the whole process (mlockall,
// SCHED_FIFO) run in a forked child so that the test process itself stays an ordinary one.
#include <gtest/gtest.h>

#include <sched.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstring>
#include <string>

#include "cairn/exec/realtime.hpp"

namespace cairn::exec {
namespace {

#if defined(__SANITIZE_ADDRESS__)
constexpr bool kAsan = true;
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
constexpr bool kAsan = true;
#else
constexpr bool kAsan = false;
#endif
#else
constexpr bool kAsan = false;
#endif

#if defined(CAIRN_TEST_UNDER_EMULATOR)
constexpr bool kUnderEmulator = true;
#else
constexpr bool kUnderEmulator = false;
#endif
#define CAIRN_SKIP_IF_EMULATED() \
  if (kUnderEmulator) GTEST_SKIP() << "fork() hangs under qemu-user on this machine; this test runs on the host build"

bool contains(const RealtimeStepResult& r, const char* text) {
  return std::string(r.message.data()).find(text) != std::string::npos;
}

// Runs `body` in a child process and returns its exit code (or -1 if it did not exit normally).
template <typename Body>
int in_child(Body body) {
  const pid_t pid = fork();
  if (pid == 0) _exit(body());
  int status = 0;
  if (waitpid(pid, &status, 0) != pid || !WIFEXITED(status)) return -1;
  return WEXITSTATUS(status);
}

TEST(Realtime, NothingIsAttemptedWhenNothingIsConfigured) {
  const RealtimeReport report = apply_realtime(RealtimeConfig{});
  for (const auto& s : report.steps) EXPECT_FALSE(s.attempted);
  EXPECT_TRUE(report.all_ok());
}

TEST(Realtime, PrefaultingTheStackWithinItsLimitSucceeds) {
  RealtimeConfig c;
  c.prefault_stack_bytes = 256 * 1024;
  const RealtimeReport report = apply_realtime(c);
  const auto& s = report.step(RealtimeStep::kPrefaultStack);
  EXPECT_TRUE(s.attempted);
  EXPECT_EQ(s.status, Status::kOk) << s.message.data();
}

TEST(Realtime, PrefaultingMoreThanTheStackLimitIsRefusedWithAWarning) {
  rlimit limit{};
  ASSERT_EQ(getrlimit(RLIMIT_STACK, &limit), 0);
  if (limit.rlim_cur == RLIM_INFINITY) GTEST_SKIP() << "unlimited stack (ulimit -s unlimited): nothing to refuse";
  const RealtimeStepResult r = prefault_stack(static_cast<std::size_t>(limit.rlim_cur));
  EXPECT_EQ(r.status, Status::kOutOfRange);
  EXPECT_TRUE(contains(r, "stack limit")) << r.message.data();
}

TEST(Realtime, AnInvalidPriorityOrCpuIsRefusedWithoutTryingTheSystemCall) {
  const RealtimeStepResult p = set_fifo_priority(500);
  EXPECT_EQ(p.status, Status::kOutOfRange);
  EXPECT_TRUE(contains(p, "500")) << p.message.data();
  const RealtimeStepResult c = set_cpu_affinity(CPU_SETSIZE + 5);
  EXPECT_EQ(c.status, Status::kOutOfRange);
  EXPECT_TRUE(contains(c, "CPU")) << c.message.data();
}

TEST(Realtime, PinningToACpuThisProcessMayUseSucceeds) {
  CAIRN_SKIP_IF_EMULATED();
  cpu_set_t allowed;
  ASSERT_EQ(sched_getaffinity(0, sizeof(allowed), &allowed), 0);
  int cpu = 0;
  while (cpu < CPU_SETSIZE && !CPU_ISSET(cpu, &allowed)) ++cpu;
  ASSERT_LT(cpu, CPU_SETSIZE);
  const int code = in_child([cpu] { return ok(set_cpu_affinity(cpu).status) ? 0 : 1; });
  EXPECT_EQ(code, 0);
}

TEST(Realtime, UnprivilegedLockAndPriorityGiveEpermWarningsAndTheProcessContinues) {
  CAIRN_SKIP_IF_EMULATED();
  // Drop to an unprivileged user with no memlock or rtprio allowance, as cairn-fsw run by an ordinary user.
  const int code = in_child([] {
    const rlimit zero{0, 0};
    if (setrlimit(RLIMIT_MEMLOCK, &zero) != 0 || setrlimit(RLIMIT_RTPRIO, &zero) != 0) return 10;
    if (geteuid() == 0 && setuid(65534) != 0) return 11;
    RealtimeConfig c;
    c.lock_memory = true;
    c.fifo_priority = 80;
    const RealtimeReport report = apply_realtime(c);
    const auto& lock = report.step(RealtimeStep::kLockMemory);
    const auto& prio = report.step(RealtimeStep::kFifoPriority);
    if (report.all_ok()) return 20;
    // AddressSanitizer intercepts mlockall as a no-op that succeeds, so the lock step is checked elsewhere only.
    if (!kAsan && (lock.status != Status::kUnsupported || lock.os_error != EPERM || !contains(lock, "EPERM"))) return 21;
    if (!kAsan && !contains(lock, "continuing")) return 22;
    if (prio.status != Status::kUnsupported || !contains(prio, "EPERM") || !contains(prio, "continuing")) return 23;
    return 0;
  });
  EXPECT_EQ(code, 0) << "child exit code (see the test body for its meaning)";
}

TEST(Realtime, LockingMemoryAndFifoPriorityWhenPermitted) {
  CAIRN_SKIP_IF_EMULATED();
  if (kAsan) GTEST_SKIP() << "AddressSanitizer replaces mlockall with a no-op: nothing to check";
  const int code = in_child([] {
    RealtimeConfig c;
    c.lock_memory = true;
    c.fifo_priority = 1;
    const RealtimeReport report = apply_realtime(c);
    if (report.all_ok()) return 0;
    // Not permitted here (no CAP_IPC_LOCK / CAP_SYS_NICE in this container): the warning must say why.
    for (const auto& s : report.steps) {
      if (s.attempted && !ok(s.status) && (s.message[0] == '\0' || !contains(s, "warning"))) return 2;
    }
    return 1;
  });
  ASSERT_GE(code, 0);
  EXPECT_NE(code, 2) << "a failed step must carry a warning text";
  if (code == 1) std::printf("[  NOTE    ] real-time steps not permitted on this machine; warnings checked\n");
}

}  // namespace
}  // namespace cairn::exec
