// How deep the flight code's stack goes, against the stack that cairn-fsw's real-time setup pre-faults and
// locks (config/rover.yaml, realtime.prefault_stack_kib). A page of stack first touched inside the loop is a
// page fault on the real-time path, so the pre-fault must cover the deepest call. Each workload runs on a thread
// whose stack is a mapping painted with a pattern; afterwards the lowest overwritten byte gives the high-water
// mark. The deepest frames are Eigen's: the self-adjoint eigensolver on the 3N×3N body covariance (N up to
// kMaxBodyPoints) keeps its fixed-maximum-size temporaries on the stack.
#include <gtest/gtest.h>
#include <pthread.h>
#include <sys/mman.h>

#include <cstdio>
#include <cstring>
#include <functional>
#include <memory>
#include <random>
#include <vector>

#include "cairn/app/fsw_config.hpp"
#include "cairn/estimation/rigid_body_fusion.hpp"
#include "cairn/test/shared_data.hpp"
#include "rover_slam_support.hpp"

namespace cairn::slam {
using namespace estimation;
namespace {

constexpr unsigned char kPaint = 0xA5;
constexpr std::size_t kProbeStack = 8u << 20;  // room for any depth the workloads could reach

// Runs `work` on a thread with a painted stack of kProbeStack bytes; returns the bytes of it ever used.
std::size_t stack_high_water(const std::function<void()>& work) {
  void* base = ::mmap(nullptr, kProbeStack, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS | MAP_STACK, -1, 0);
  if (base == MAP_FAILED) return 0;
  std::memset(base, kPaint, kProbeStack);
  pthread_attr_t attr;
  pthread_attr_init(&attr);
  pthread_attr_setstack(&attr, base, kProbeStack);
  pthread_t thread;
  auto body = [](void* arg) -> void* {
    (*static_cast<const std::function<void()>*>(arg))();
    return nullptr;
  };
  const int rc = pthread_create(&thread, &attr, body, const_cast<std::function<void()>*>(&work));
  pthread_attr_destroy(&attr);
  if (rc != 0) {
    ::munmap(base, kProbeStack);
    return 0;
  }
  pthread_join(thread, nullptr);
  const auto* bytes = static_cast<const unsigned char*>(base);
  std::size_t untouched = 0;
  while (untouched < kProbeStack && bytes[untouched] == kPaint) ++untouched;  // the stack grows down
  ::munmap(base, kProbeStack);
  return kProbeStack - untouched;
}

// The stack the real-time setup pre-faults, from the shipped configuration.
std::size_t prefaulted_stack() {
  app::FswConfig c;
  std::string error;
  EXPECT_TRUE(app::load_fsw_config((test::source_dir() / "config" / "rover.yaml").string(), c, error)) << error;
  return c.realtime.prefault_stack_bytes;
}

// What the budget check allows: the flight code may use three quarters of the pre-fault (the rest is for the
// executive, the drivers and libc around it). Sanitizers multiply frame sizes, so there it is only printed.
void expect_within_budget(std::size_t used, const char* what) {
  const std::size_t prefault = prefaulted_stack();
  std::printf("%s: stack high-water %zu KiB (pre-faulted %zu KiB, budget %zu KiB)\n", what, used >> 10, prefault >> 10,
              (prefault * 3 / 4) >> 10);
  ASSERT_GT(used, 0u) << "the probe thread did not run";
  if (CAIRN_STACK_SANITIZED) GTEST_SKIP() << "sanitizer build: frame sizes are not the flight build's";
  EXPECT_LE(used, prefault * 3 / 4) << what << " goes deeper than the pre-faulted stack allows";
}

// The largest body (kMaxBodyPoints points) through both covariance splits: criterion 2 runs the eigensolver in
// its LM loop.
TEST(StackBudget, RigidBodyFusionAtTheLargestBodyFitsThePrefaultedStack) {
  const int count = kMaxBodyPoints;
  const int n = 3 * count;
  std::mt19937 rng(7);
  std::normal_distribution<double> gauss(0.0, 1.0);
  std::vector<Eigen::Vector3d> points;
  std::vector<int> offsets;
  for (int i = 0; i < count; ++i) {
    points.emplace_back(0.3 * gauss(rng), 0.3 * gauss(rng), 0.2 * gauss(rng));
    offsets.push_back(3 * i);
  }
  Eigen::MatrixXd a(n, n);
  for (int r = 0; r < n; ++r) {
    for (int c = 0; c < n; ++c) a(r, c) = 0.01 * gauss(rng);
  }
  const Eigen::MatrixXd p = a * a.transpose() + 1e-4 * Eigen::MatrixXd::Identity(n, n);
  auto ws = std::make_unique<RigidBodyFusionWorkspace>();
  auto fusion = std::make_unique<RigidBodyFusion>();
  Status status[2] = {Status::kInvalidInput, Status::kInvalidInput};
  const std::size_t used = stack_high_water([&] {
    RigidBodyFusionConfig config;
    config.split = CovarianceSplit::kMaxBodyPointCovariance;
    status[0] = fuse_rigid_body(points, offsets, CovarianceView::dense(p), config, *ws, *fusion);
    config.split = CovarianceSplit::kMaxPoseCovariance;
    status[1] = fuse_rigid_body(points, offsets, CovarianceView::dense(p), config, *ws, *fusion);
  });
  EXPECT_EQ(status[0], Status::kOk);
  EXPECT_EQ(status[1], Status::kOk);
  expect_within_budget(used, "rigid-body fusion, 32 points");
}

// RoverSlam's frame pipeline (prediction, association, RANSAC, batched updates, landmark creation, rigid-body
// creation and virtual observations) over 40 s of the synthetic Mars yard, which makes rigid bodies.
TEST(StackBudget, RoverSlamOnTheSyntheticYardFitsThePrefaultedStack) {
  test::WorldConfig wc;
  wc.seed = 1;
  wc.duration_s = 40.0;
  auto frame = std::make_unique<vision::FeatureFrame>();
  auto world = std::make_unique<test::World>(wc);
  auto slam = std::make_unique<RoverSlam>();
  ASSERT_EQ(slam->init(test::rover_slam_test_config(), world->lens(), world->extrinsic()), Status::kOk);
  const std::size_t used = stack_high_water([&] { (void)test::run_world(*world, *slam, *frame); });
  EXPECT_GT(slam->health().rigid_bodies_created, 0u) << "the workload must reach rigid-body creation";
  EXPECT_GT(slam->health().rigid_body_updates_accepted, 0u);
  expect_within_budget(used, "RoverSlam, 40 s synthetic yard");
}

}  // namespace
}  // namespace cairn::slam
