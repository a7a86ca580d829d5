// One fusion loop for the flight program and the tools: cairn-slam over a recording and cairn-fsw --replay (fast,
// under the executive) with the same configuration write byte-identical trajectories, with odometry and with a
// camera alone. Both run fsw/slam's FusionLoop; this test is what keeps a tool's figure a flight figure.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <unistd.h>

#include "cairn/test/run_command.hpp"
#include "test_recording.hpp"

namespace fs = std::filesystem;

namespace cairn::test {
namespace {

std::string read_text(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

class FswReplay : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("cairn_fsw_replay_identity_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override {
    if (!HasFailure()) fs::remove_all(dir_);
  }

  // config/rover.yaml with `extra` appended under the estimator section (empty: as it is).
  fs::path config(const std::string& estimator_lines) {
    std::string text = read_text(fs::path(CAIRN_SOURCE_DIR) / "config" / "rover.yaml");
    if (!estimator_lines.empty()) {
      const std::string key = "\nestimator:\n";
      const auto at = text.find(key);
      EXPECT_NE(at, std::string::npos) << "config/rover.yaml has no estimator section";
      if (at != std::string::npos) text.insert(at + key.size(), estimator_lines);
    }
    fs::copy_file(fs::path(CAIRN_SOURCE_DIR) / "config" / "rover.dbc", dir_ / "rover.dbc",
                  fs::copy_options::overwrite_existing);
    const fs::path p = dir_ / "rover.yaml";
    std::ofstream(p) << text;
    return p;
  }

  // Runs both tools on the recording; returns the two trajectories (fsw first).
  std::pair<std::string, std::string> fly_both(const fs::path& cfg, const fs::path& rec) {
    const fs::path fsw_out = dir_ / "fsw.tum";
    const fs::path slam_out = dir_ / "slam.tum";
    const CommandResult f = run_command(std::string(CAIRN_FSW_EXE) + " --config " + cfg.string() + " --replay " +
                                        rec.string() + " --telemetry 127.0.0.1:9 --trajectory " + fsw_out.string() +
                                        " 2>&1");
    EXPECT_EQ(f.exit_code, 0) << f.output;
    const CommandResult s = run_command(std::string(CAIRN_SLAM_EXE) + " --recording " + rec.string() + " --config " +
                                        cfg.string() + " --camera-from-config --out " + slam_out.string() +
                                        " --quiet 2>&1");
    EXPECT_EQ(s.exit_code, 0) << s.output;
    return {read_text(fsw_out), read_text(slam_out)};
  }

  fs::path dir_;
};

std::size_t lines(const std::string& s) {
  std::size_t n = 0;
  for (char c : s) n += c == '\n' ? 1 : 0;
  return n;
}

TEST_F(FswReplay, CairnSlamAndCairnFswGiveByteIdenticalTrajectories) {
  TestRecordingOptions o;
  o.duration_s = 4.0;
  o.camera_rate_hz = 10.0;
  ASSERT_EQ(write_test_recording(dir_ / "rec", o), "");
  const auto [fsw, slam] = fly_both(config(""), dir_ / "rec");
  ASSERT_GE(lines(fsw), 35u) << "a pose per fused frame of 4 s at 10 Hz";
  EXPECT_EQ(lines(fsw), lines(slam));
  EXPECT_TRUE(fsw == slam) << "cairn-fsw:\n" << fsw.substr(0, 400) << "\ncairn-slam:\n" << slam.substr(0, 400);
}

TEST_F(FswReplay, CameraOnlyTrajectoriesAreByteIdenticalToo) {
  TestRecordingOptions o;
  o.duration_s = 4.0;
  o.camera_rate_hz = 10.0;
  o.can = false;
  ASSERT_EQ(write_test_recording(dir_ / "rec", o), "");
  const auto [fsw, slam] = fly_both(config("  motion: constant_velocity\n"), dir_ / "rec");
  ASSERT_GE(lines(fsw), 35u);
  EXPECT_EQ(lines(fsw), lines(slam));
  EXPECT_TRUE(fsw == slam) << "cairn-fsw:\n" << fsw.substr(0, 400) << "\ncairn-slam:\n" << slam.substr(0, 400);
}

}  // namespace
}  // namespace cairn::test
