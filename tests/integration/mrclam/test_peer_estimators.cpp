// The peers of the EKF on MRCLAM (PF-08, PF-13, EST-75, TSL ids in tools/slam, TMR ids in tools/mrclam): FastSLAM
// 2.0, seed 004's RBPF and the minimum-energy observer read the recording through the same decoder and executive as the EKF runner, with
// the same settings file and the recording's calibration, are scored the same way, keep the replay loop off the
// heap, and `--estimator` refuses what an estimator cannot run. The ATE bounds are
// loose on purpose (real data, one seed): the comparison with the EKF is the bench's (docs/estimators.md).
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <utility>

#include <gtest/gtest.h>
#include <unistd.h>

#include "cairn/mrclam/mrclam.hpp"
#include "cairn/mrclam/particle_slam.hpp"
#include "cairn/mrclam/slam2d.hpp"
#include "cairn/test/alloc_guard.hpp"
#include "cairn/test/run_command.hpp"
#include "cairn/test/shared_data.hpp"

namespace {

namespace fs = std::filesystem;
using cairn::mrclam::EstimatorKind;

void arm() { cairn::test::alloc_guard_arm(); }
void disarm() { cairn::test::alloc_guard_disarm(); }

// Robot 1 encoded once for the tests of this file.
class PeerEstimators : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    const auto src = cairn::test::shared_data("mrclam-ds6");
    if (!src) return;
    rec_ = new fs::path(fs::temp_directory_path() / ("cairn-peer-estimators-" + std::to_string(::getpid())));
    (void)cairn::mrclam::encode_robot(*src, 1, *rec_);
  }
  static void TearDownTestSuite() {
    if (rec_ != nullptr) fs::remove_all(*rec_);
    delete rec_;
    rec_ = nullptr;
  }
  static fs::path* rec_;
};
fs::path* PeerEstimators::rec_ = nullptr;

#define REQUIRE_RECORDING()                                                                        \
  do {                                                                                             \
    if (rec_ == nullptr) GTEST_SKIP() << "../shared/data/mrclam-ds6 absent: no MRCLAM recording"; \
  } while (false)

cairn::mrclam::Slam2dResult run(EstimatorKind kind, const fs::path& rec, std::uint64_t& heap) {
  cairn::mrclam::Slam2dOptions o = cairn::mrclam::load_slam_options(rec);
  o.heap_arm = arm;
  o.heap_disarm = disarm;
  o.settings.fastslam.particles = 30;
  o.settings.rbpf.particles = 30;
  const cairn::mrclam::Slam2dResult r = cairn::mrclam::run_planar_estimator(kind, rec, o);
  heap = cairn::test::alloc_guard_counts().total();
  return r;
}

// A particle filter at M = 30 on robot 1: off the heap in the replay loop, every landmark mapped, and an ATE and
// landmark RMS well below dead reckoning's 1.1 m (docs/real-data.md; the EKF 0.155 m).
void expect_particle_filter_follows_robot_one(EstimatorKind kind, const char* name, const fs::path& rec) {
  std::uint64_t heap = 1;
  const cairn::mrclam::Slam2dResult r = run(kind, rec, heap);
  ASSERT_TRUE(r.aligned.ok()) << r.aligned.error;
  std::printf("%s, M = 30, robot 1: ATE %.3f m, landmark RMS %.3f m, %zu scans, heap calls %llu\n", name,
              r.aligned.ate_rmse_m, r.landmark_rms_m, r.scans, static_cast<unsigned long long>(heap));
  EXPECT_TRUE(cairn::test::alloc_guard_active());
  EXPECT_EQ(heap, 0u);
  EXPECT_EQ(r.prediction_failures, 0u);
  EXPECT_EQ(r.landmarks, 15);
  EXPECT_EQ(r.landmarks_compared, 15u);
  EXPECT_GT(r.scans, 1000u);
  EXPECT_FALSE(r.step_ns.empty());
  EXPECT_LT(r.aligned.ate_rmse_m, 0.4);
  EXPECT_LT(r.landmark_rms_m, 0.4);
}

// FastSLAM 2.0: seeds 1-3 gave 0.13-0.23 m.
TEST_F(PeerEstimators, FastSlamOnMrclamRobotOneFollowsTheRobotWithoutHeapInTheReplayLoop) {
  REQUIRE_RECORDING();
  expect_particle_filter_follows_robot_one(EstimatorKind::kFastSlam2, "FastSLAM 2.0", *rec_);
}

// Seed 004's RBPF (FastSLAM 1.0): MRCLAM's barcodes are the association, so on this recording it differs from
// FastSLAM 2.0 in its proposal and in tracking unkeyed landmarks (there are none) only; seed 1 gave 0.187 m.
TEST_F(PeerEstimators, RbpfOnMrclamRobotOneFollowsTheRobotWithoutHeapInTheReplayLoop) {
  REQUIRE_RECORDING();
  expect_particle_filter_follows_robot_one(EstimatorKind::kRbpf, "RBPF (FastSLAM 1.0)", *rec_);
}

TEST_F(PeerEstimators, MinimumEnergyObserverOnMrclamRobotOneFollowsTheRobotWithoutHeapInTheReplayLoop) {
  REQUIRE_RECORDING();
  std::uint64_t heap = 1;
  const cairn::mrclam::Slam2dResult r = run(EstimatorKind::kMinimumEnergy, *rec_, heap);
  ASSERT_TRUE(r.aligned.ok()) << r.aligned.error;
  std::printf("ME observer, robot 1: ATE %.3f m (unaligned %.3f), landmark RMS %.3f m, heap calls %llu\n",
              r.aligned.ate_rmse_m, r.unaligned.ate_rmse_m, r.landmark_rms_m, static_cast<unsigned long long>(heap));
  EXPECT_EQ(heap, 0u);
  EXPECT_EQ(r.landmarks, 15);
  EXPECT_EQ(r.landmarks_compared, 15u);
  EXPECT_LT(r.aligned.ate_rmse_m, 0.3);
  EXPECT_LT(r.unaligned.ate_rmse_m, 0.4);  // the Procrustes heading keeps the world frame
}

TEST_F(PeerEstimators, TwoRunsWithOneSeedGiveTheSameTrajectoryAndAnotherSeedAnother) {
  REQUIRE_RECORDING();
  cairn::mrclam::Slam2dOptions o = cairn::mrclam::load_slam_options(*rec_);
  o.max_frames = 20000;  // 200 s of the log
  o.record_timing = false;
  o.settings.fastslam.particles = 10;
  o.settings.fastslam.seed = 1;
  const cairn::mrclam::Slam2dResult a = cairn::mrclam::run_fastslam2(*rec_, o);
  const cairn::mrclam::Slam2dResult b = cairn::mrclam::run_fastslam2(*rec_, o);
  o.settings.fastslam.seed = 2;
  const cairn::mrclam::Slam2dResult c = cairn::mrclam::run_fastslam2(*rec_, o);
  ASSERT_EQ(a.estimate.size(), b.estimate.size());
  ASSERT_GT(a.estimate.size(), 1000u);
  bool same = true, differs = false;
  for (std::size_t k = 0; k < a.estimate.size(); ++k) {
    same = same && a.estimate[k].position == b.estimate[k].position;
    differs = differs || (k < c.estimate.size() && a.estimate[k].position != c.estimate[k].position);
  }
  EXPECT_TRUE(same);
  EXPECT_TRUE(differs);
}

// An estimator asked for a recording it cannot run stops with a message and exit code 2 (cairn-mrclam slam and
// cairn-slam run the same command line).
TEST_F(PeerEstimators, AnEstimatorAskedForWhatItDoesNotSupportIsAClearError) {
  REQUIRE_RECORDING();
  // The robot's recording with one detection's landmark id taken away (id 0: none): the ME observer has no
  // association of its own.
  const fs::path nn = rec_->string() + "-nn";
  fs::create_directories(nn);
  for (const auto& e : fs::directory_iterator(*rec_)) fs::copy(e.path(), nn / e.path().filename());
  {
    std::ifstream in(nn / "detections.csv");
    std::string csv((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    in.close();
    std::size_t line = 0;
    while (line < csv.size() && csv[line] == '#') line = csv.find('\n', line) + 1;
    const std::size_t id_begin = csv.find(',', line) + 1, id_end = csv.find(',', id_begin);
    ASSERT_LT(id_end, csv.size());
    csv.replace(id_begin, id_end - id_begin, "0");
    std::ofstream(nn / "detections.csv") << csv;
  }
  const std::string tool = CAIRN_MRCLAM_TOOL;
  const cairn::test::CommandResult me = cairn::test::run_command(tool + " slam " + nn.string() + " --estimator me 2>&1");
  EXPECT_EQ(me.exit_code, 2) << me.output;
  EXPECT_NE(me.output.find("all carry a landmark id"), std::string::npos) << me.output;
  const cairn::test::CommandResult bogus =
      cairn::test::run_command(tool + " slam " + rec_->string() + " --estimator ukf 2>&1");
  EXPECT_EQ(bogus.exit_code, 2) << bogus.output;
  EXPECT_NE(bogus.output.find("expected ekf, fastslam2, rbpf or me"), std::string::npos) << bogus.output;
  for (const std::string estimator : {"fastslam2", "rbpf"}) {
    const cairn::test::CommandResult too_many = cairn::test::run_command(
        tool + " slam " + rec_->string() + " --estimator " + estimator + " --particles 100000 2>&1");
    EXPECT_EQ(too_many.exit_code, 2) << too_many.output;
    EXPECT_NE(too_many.output.find(estimator + ": --particles must be"), std::string::npos) << too_many.output;
    EXPECT_NE(too_many.output.find("CAIRN_MAX_PARTICLES"), std::string::npos) << too_many.output;
  }
  fs::remove_all(nn);
}

// A particle filter's M comes from its section of the settings file (the file the EKF reads: fastslam for
// FastSLAM 2.0, rbpf for the RBPF), and --particles overrides it: a section asking for more particles than the
// build holds is refused, the same file with --particles 5 runs with M = 5.
TEST_F(PeerEstimators, FastSlamReadsItsParticleCountFromTheSettingsFileAndTheFlagOverridesIt) {
  REQUIRE_RECORDING();
  std::string text;
  {
    std::ifstream in(cairn::mrclam::default_range_bearing_config());
    text.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  }
  const std::string tool = CAIRN_MRCLAM_TOOL;
  for (const auto& [estimator, section] :
       {std::pair<std::string, std::string>{"fastslam2", "fastslam:"}, std::pair<std::string, std::string>{"rbpf", "rbpf:"}}) {
    std::string edited = text;
    const std::size_t at = edited.find("  particles: ", edited.find("\n" + section));
    ASSERT_NE(at, std::string::npos) << section;
    edited.replace(at, edited.find('\n', at) - at, "  particles: 100000");
    const fs::path config = rec_->string() + "-many-particles.yaml";
    std::ofstream(config) << edited;
    const std::string base = tool + " slam " + rec_->string() + " --estimator " + estimator + " --config " +
                             config.string();
    const cairn::test::CommandResult from_file = cairn::test::run_command(base + " 2>&1");
    EXPECT_EQ(from_file.exit_code, 2) << from_file.output;
    EXPECT_NE(from_file.output.find("CAIRN_MAX_PARTICLES"), std::string::npos) << from_file.output;
    const cairn::test::CommandResult flag = cairn::test::run_command(base + " --particles 5 2>&1");
    EXPECT_EQ(flag.exit_code, 0) << flag.output;
    EXPECT_NE(flag.output.find("estimator " + estimator + ": M = 5 particles"), std::string::npos) << flag.output;
    fs::remove(config);
  }
}

// cairn-slam's camera mode runs the EKF (fsw/slam): a peer estimator there is refused with exit 2 and a reason,
// `--estimator ekf` is accepted and dropped (the camera mode then reports what the folder lacks, exit 1).
TEST(CairnSlam, ACameraRecordingRefusesAPeerEstimator) {
#ifndef CAIRN_SLAM_TOOL
  GTEST_SKIP() << "cairn-slam is not part of this build";
#else
  const fs::path d = fs::temp_directory_path() / ("cairn-peer-camera-" + std::to_string(::getpid()));
  fs::create_directories(d / "camera0");
  const std::string tool = CAIRN_SLAM_TOOL;
  for (const std::string estimator : {"fastslam2", "rbpf"}) {
    const cairn::test::CommandResult peer =
        cairn::test::run_command(tool + " " + d.string() + " --estimator " + estimator + " 2>&1");
    EXPECT_EQ(peer.exit_code, 2) << peer.output;
    EXPECT_NE(peer.output.find("runs the EKF only"), std::string::npos) << peer.output;
  }
  const cairn::test::CommandResult ekf =
      cairn::test::run_command(tool + " " + d.string() + " --estimator ekf --out " + (d / "o.tum").string() + " 2>&1");
  EXPECT_EQ(ekf.exit_code, 1) << ekf.output;
  EXPECT_NE(ekf.output.find("recording.yaml"), std::string::npos) << ekf.output;
  fs::remove_all(d);
#endif
}

}  // namespace
