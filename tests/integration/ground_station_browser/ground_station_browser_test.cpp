// The Open MCT station end to end: cairn-ground --listen --serve, a headless Chromium on its page (puppeteer-core,
// station_browser_check.cjs), and a real-time replay of a test recording by cairn-fsw into the ground while the
// page is open, with a restart of the ground in the middle of it. Skips only when Chromium cannot start.
#include <gtest/gtest.h>
#include <signal.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <string>
#include <vector>

#include "subprocess.hpp"
#include "test_recording.hpp"

namespace fs = std::filesystem;
using cairn::test::Subprocess;

namespace {

std::string served_url(const std::string& line) {
  const auto at = line.find("http://");
  return at == std::string::npos ? "" : line.substr(at, line.find_first_of(" \n", at) - at);
}

std::string read_all(const fs::path& p) {
  std::string out;
  if (FILE* f = std::fopen(p.c_str(), "r")) {
    char buf[4096];
    std::size_t n = 0;
    while ((n = std::fread(buf, 1, sizeof buf, f)) > 0) out.append(buf, n);
    std::fclose(f);
  }
  return out;
}

TEST(GroundStationBrowser, PageShowsLiveTelemetryMapAndEveryIcdFieldOfARealReplayAndSurvivesAGroundRestart) {
  const auto started = std::chrono::steady_clock::now();
  const fs::path dir = fs::path(CAIRN_TEST_ARTIFACTS) / "run";
  fs::remove_all(dir);
  fs::create_directories(dir);
  const fs::path node_modules = fs::path(CAIRN_SOURCE_DIR) / "toolchain/node/node_modules";
  ASSERT_TRUE(fs::exists(node_modules / "puppeteer-core")) << "puppeteer-core is missing: run toolchain/run setup";
  ASSERT_TRUE(fs::exists(node_modules / "openmct/dist/openmct.js")) << "Open MCT is missing: run toolchain/run setup";

  cairn::test::TestRecordingOptions recording;
  recording.duration_s = 8.0;
  recording.yaw_rate_radps = 0.3;
  ASSERT_EQ(cairn::test::write_test_recording(dir / "recording", recording), "");
  // The default rover in real time, but without the real-time section (SCHED_FIFO, pinning, mlockall): a test on a
  // shared machine replays at wall speed and nothing more.
  std::string config = read_all(fs::path(CAIRN_SOURCE_DIR) / "config/rover.yaml");
  for (const auto& [from, to] : {std::pair<std::string, std::string>{"  lock_memory: true", "  lock_memory: false"},
                                 {"  fifo_priority: 80", "  fifo_priority: 0"},
                                 {"  cpu: 1 ", "  cpu: -1 "}}) {
    const auto at = config.find(from);
    ASSERT_NE(at, std::string::npos) << from;
    config.replace(at, from.size(), to);
  }
  {
    std::FILE* f = std::fopen((dir / "rover.yaml").c_str(), "w");
    ASSERT_NE(f, nullptr);
    std::fputs(config.c_str(), f);
    std::fclose(f);
  }
  fs::copy_file(fs::path(CAIRN_SOURCE_DIR) / "config/rover.dbc", dir / "rover.dbc");

  Subprocess ground({CAIRN_GROUND_EXE, "--listen", "127.0.0.1:0", "--serve", "127.0.0.1:0"},
                    (dir / "ground_stdout.txt").string());
  ASSERT_TRUE(ground.ok());
  const std::string listening = ground.wait_for_stderr_line("listening on", 10000);
  const auto colon = listening.rfind(':');
  ASSERT_NE(colon, std::string::npos) << ground.stderr_text();
  const std::string udp_port = std::to_string(std::stoi(listening.substr(colon + 1)));
  const std::string url = served_url(ground.wait_for_stderr_line("serving http://", 10000));
  ASSERT_FALSE(url.empty()) << ground.stderr_text();

  const fs::path screenshot = fs::path(CAIRN_TEST_ARTIFACTS) / "ground_station.png";
  fs::remove(screenshot);
  // The check starts the replay once the page is up, so the data arrives live, and restarts the ground during it.
  setenv("CAIRN_NODE_MODULES", node_modules.c_str(), 1);
  const std::string http_port = url.substr(url.rfind(':') + 1, url.size() - url.rfind(':') - 2);
  setenv("CAIRN_GROUND_PID", std::to_string(ground.pid()).c_str(), 1);
  const std::string restart = std::string("[\"") + CAIRN_GROUND_EXE + "\", \"--listen\", \"127.0.0.1:" + udp_port +
                              "\", \"--serve\", \"127.0.0.1:" + http_port + "\"]";
  setenv("CAIRN_GROUND_RESTART", restart.c_str(), 1);
  Subprocess check(
      {"node", CAIRN_BROWSER_CHECK, url, std::string(CAIRN_SOURCE_DIR) + "/docs/telemetry-icd.md", screenshot.string(),
       CAIRN_FSW_EXE, "--config", (dir / "rover.yaml").string(), "--replay", (dir / "recording").string(),
       "--realtime", "--telemetry", "127.0.0.1:" + udp_port},
      (dir / "check_stdout.txt").string());
  ASSERT_TRUE(check.ok());
  const int code = check.wait(90000);
  const std::string out = read_all(dir / "check_stdout.txt");
  kill(ground.pid(), SIGINT);  // the check has stopped it already for the restart, unless it failed before
  EXPECT_EQ(ground.wait(10000), 0) << ground.stderr_text();
  std::printf("%s%s", out.c_str(), check.stderr_text().c_str());
  if (code == 77) GTEST_SKIP() << out;
  ASSERT_EQ(code, 0) << out << check.stderr_text();
  ASSERT_TRUE(fs::exists(screenshot));
  std::printf("screenshot: %s\n", screenshot.c_str());
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
  std::printf("browser test took %.1f s\n", seconds);
  EXPECT_LT(seconds, 60.0);
}

}  // namespace
