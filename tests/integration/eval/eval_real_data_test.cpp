// cairn-eval on other systems' real trajectories (../shared/data/trajectories, from evo's test data), checked
// against ate_oracle.py: an independent numpy association + Umeyama + ATE that shares no code with tools/eval.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <ostream>
#include <string>

#include "cairn/eval/metrics.hpp"
#include "cairn/eval/trajectory.hpp"
#include "cairn/test/run_command.hpp"
#include "cairn/test/shared_data.hpp"

namespace {

using namespace cairn::eval;

using cairn::test::json_number;

// Exit status and combined output.
cairn::test::CommandResult run(const std::string& command) { return cairn::test::run_command(command + " 2>&1"); }

void expect_relative(double actual, double expected, double rel, const char* what) {
  EXPECT_NEAR(actual, expected, rel * std::max(std::fabs(expected), 1e-9)) << what;
}

struct Case {
  const char* name;
  const char* gt;
  TrajectoryFormat gt_format;
  const char* gt_times;  // "" for the line index
  const char* est;
  TrajectoryFormat est_format;
  const char* est_times;
  AlignMode align;
};

const Case kCases[] = {
    {"kitti00_orb_se3", "KITTI_00_gt.txt", TrajectoryFormat::kKitti, "", "KITTI_00_ORB.txt", TrajectoryFormat::kKitti,
     "", AlignMode::kSe3},
    {"kitti00_orb_sim3_timed", "KITTI_00_gt.txt", TrajectoryFormat::kKitti, "KITTI_00_gt_times.txt",
     "KITTI_00_ORB.txt", TrajectoryFormat::kKitti, "KITTI_00_gt_times.txt", AlignMode::kSim3},
    {"kitti00_sptam_se3", "KITTI_00_gt.txt", TrajectoryFormat::kKitti, "", "KITTI_00_SPTAM.txt",
     TrajectoryFormat::kKitti, "", AlignMode::kSe3},
    {"kitti00_sptam_none", "KITTI_00_gt.txt", TrajectoryFormat::kKitti, "", "KITTI_00_SPTAM.txt",
     TrajectoryFormat::kKitti, "", AlignMode::kNone},
    {"fr1xyz_rgbdslam_se3", "freiburg1_xyz-groundtruth.txt", TrajectoryFormat::kTum, "", "freiburg1_xyz-rgbdslam.txt",
     TrajectoryFormat::kTum, "", AlignMode::kSe3},
    {"fr1xyz_rgbdslam_sim3", "freiburg1_xyz-groundtruth.txt", TrajectoryFormat::kTum, "",
     "freiburg1_xyz-rgbdslam.txt", TrajectoryFormat::kTum, "", AlignMode::kSim3},
    {"fr1xyz_orb_mono_sim3", "freiburg1_xyz-groundtruth.txt", TrajectoryFormat::kTum, "",
     "freiburg1_xyz-ORB_kf_mono.txt", TrajectoryFormat::kTum, "", AlignMode::kSim3},
};
const EvalOptions kOptions{};  // default association tolerance (0.02 s) and RPE segments

// ctest runs each case in its own process, so each case starts the oracle for itself.
class RealTrajectories : public ::testing::TestWithParam<Case> {};

void PrintTo(const Case& c, std::ostream* os) { *os << c.name; }

TEST_P(RealTrajectories, AteAgreesWithAnIndependentNumpyComputation) {
  CAIRN_REQUIRE_SHARED_DATA(dir, "trajectories");
  const Case& c = GetParam();
  const auto path = [&](const char* f) { return (dir / f).string(); };
  const auto times = [&](const char* f) { return std::string(f).empty() ? std::string() : path(f); };
  const LoadResult gt = read_trajectory(path(c.gt), c.gt_format, times(c.gt_times));
  const LoadResult est = read_trajectory(path(c.est), c.est_format, times(c.est_times));
  ASSERT_TRUE(gt.ok()) << gt.error;
  ASSERT_TRUE(est.ok()) << est.error;
  EvalOptions options = kOptions;
  options.align = c.align;
  const EvalResult r = evaluate(gt.trajectory, est.trajectory, options);
  ASSERT_TRUE(r.ok()) << r.error;

  const auto fmt = [](TrajectoryFormat f) { return f == TrajectoryFormat::kTum ? "tum" : "kitti"; };
  const auto arg_times = [&](const char* f) { return std::string(f).empty() ? std::string("-") : path(f); };
  const cairn::test::CommandResult oracle = run(std::string("/usr/bin/python3 ") + CAIRN_EVAL_ORACLE + " " + path(c.gt) + " " +
                               fmt(c.gt_format) + " " + arg_times(c.gt_times) + " " + path(c.est) + " " +
                               fmt(c.est_format) + " " + arg_times(c.est_times) + " " + to_string(c.align) + " " +
                               std::to_string(options.max_dt.seconds_f()));
  if (oracle.exit_code != 0 &&
      (oracle.output.find("No module named") != std::string::npos || oracle.output.find("not found") != std::string::npos)) {
    GTEST_SKIP() << "/usr/bin/python3 with numpy is not available, no oracle to compare with: " << oracle.output;
  }
  ASSERT_EQ(oracle.exit_code, 0) << oracle.output;
  const std::string& expected = oracle.output;
  EXPECT_EQ(static_cast<double>(r.matched), json_number(expected, "matched")) << expected;
  expect_relative(r.ate_rmse_m, json_number(expected, "ate_rmse_m"), 1e-6, "ATE RMSE");
  expect_relative(r.path_length_m, json_number(expected, "path_length_m"), 1e-6, "path length");
  expect_relative(r.final_error_m, json_number(expected, "final_error_m"), 1e-6, "final error");
  expect_relative(r.alignment.scale, json_number(expected, "scale"), 1e-6, "scale");
  std::printf("[ cairn    ] %s: %zu matched, ATE %.6f m (oracle %.6f m), path %.3f m, scale %.6f\n", c.name,
              r.matched, r.ate_rmse_m, json_number(expected, "ate_rmse_m"), r.path_length_m, r.alignment.scale);
}

INSTANTIATE_TEST_SUITE_P(EvoTestData, RealTrajectories, ::testing::ValuesIn(kCases),
                         [](const ::testing::TestParamInfo<Case>& info) { return std::string(info.param.name); });

bool cli_runnable() { return !CAIRN_EVAL_CROSSCOMPILED; }

TEST(CairnEvalCli, JsonOutputMatchesTheLibrary) {
  if (!cli_runnable()) GTEST_SKIP() << "cross build: the cairn-eval binary cannot be spawned from here";
  CAIRN_REQUIRE_SHARED_DATA(dir, "trajectories");
  const std::string gt = (dir / "freiburg1_xyz-groundtruth.txt").string();
  const std::string est = (dir / "freiburg1_xyz-ORB_kf_mono.txt").string();
  const cairn::test::CommandResult out = run(std::string(CAIRN_EVAL_CLI) + " --gt " + gt + " --est " + est + " --align sim3 --json");
  ASSERT_EQ(out.exit_code, 0) << out.output;
  EvalOptions options;
  options.align = AlignMode::kSim3;
  const EvalResult r = evaluate(read_tum(gt).trajectory, read_tum(est).trajectory, options);
  EXPECT_DOUBLE_EQ(json_number(out.output, "ate_rmse_m"), r.ate_rmse_m);
  EXPECT_DOUBLE_EQ(json_number(out.output, "scale"), r.alignment.scale);
  EXPECT_EQ(json_number(out.output, "matched"), static_cast<double>(r.matched));
  EXPECT_NE(out.output.find("\"align\": \"sim3\""), std::string::npos);
}

TEST(CairnEvalCli, BadInputFailsWithFileAndLine) {
  if (!cli_runnable()) GTEST_SKIP() << "cross build: the cairn-eval binary cannot be spawned from here";
  const std::filesystem::path tmp = ::testing::TempDir();
  const std::string good = (tmp / "cairn_cli_good.tum").string();
  const std::string bad = (tmp / "cairn_cli_bad.tum").string();
  std::ofstream(good) << "0 0 0 0 0 0 0 1\n1 1 0 0 0 0 0 1\n2 2 0 0 0 0 0 1\n";
  std::ofstream(bad) << "0 0 0 0 0 0 0 1\n1 1 0 zero 0 0 0 1\n";
  const cairn::test::CommandResult out = run(std::string(CAIRN_EVAL_CLI) + " --gt " + good + " --est " + bad);
  EXPECT_NE(out.exit_code, 0);
  EXPECT_NE(out.output.find(bad + ":2:"), std::string::npos) << out.output;
  const cairn::test::CommandResult usage = run(std::string(CAIRN_EVAL_CLI) + " --gt " + good + " --est " + good + " --align affine");
  EXPECT_NE(usage.exit_code, 0);
  EXPECT_NE(usage.output.find("expected se3, sim3 or none"), std::string::npos) << usage.output;
}

TEST(CairnEvalCli, PlotWritesAPng) {
  if (!cli_runnable()) GTEST_SKIP() << "cross build: the cairn-eval binary cannot be spawned from here";
  CAIRN_REQUIRE_SHARED_DATA(dir, "trajectories");
  const std::string png = (std::filesystem::path(::testing::TempDir()) / "cairn_eval_plot.png").string();
  std::filesystem::remove(png);
  const cairn::test::CommandResult out = run(std::string(CAIRN_EVAL_CLI) + " --gt " + (dir / "freiburg1_xyz-groundtruth.txt").string() +
                            " --est " + (dir / "freiburg1_xyz-ORB_kf_mono.txt").string() + " --align sim3 --plot " +
                            png);
  if (out.exit_code != 0 && out.output.find("No module named") != std::string::npos) {
    GTEST_SKIP() << "/usr/bin/python3 with matplotlib is not available: " << out.output;
  }
  ASSERT_EQ(out.exit_code, 0) << out.output;
  ASSERT_TRUE(std::filesystem::exists(png));
  std::ifstream f(png, std::ios::binary);
  char magic[4] = {};
  f.read(magic, 4);
  EXPECT_EQ(std::string(magic + 1, 3), "PNG");
}

}  // namespace
