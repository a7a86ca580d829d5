// cairn's MAVLink 2 frames decoded by node-mavlink (decode_mavlink.js), an implementation generated from the
// official XML and independent of cairn's encoder: frames encoded here from known values, corrupted frames, and
// the frames of a real cairn-fsw replay (--mavlink), whose every ODOMETRY is checked against the CCSDS pose packet
// sent beside it and against the motion of the recording. Skips with a message where node or
// toolchain/node/node_modules (toolchain/run setup) is absent.
#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <Eigen/Geometry>
#include <nlohmann/json.hpp>
#include <regex>
#include <string>
#include <thread>
#include <vector>

#include "cairn/telemetry/decoder.hpp"
#include "cairn/telemetry/mavlink.hpp"
#include "subprocess.hpp"
#include "test_recording.hpp"

namespace cairn::telemetry::mavlink {
namespace {

namespace fs = std::filesystem;
using Bytes = std::vector<std::uint8_t>;
using nlohmann::json;

const fs::path kNodeModules = fs::path(CAIRN_SOURCE_DIR) / "toolchain" / "node" / "node_modules";
const fs::path kScript = fs::path(CAIRN_SOURCE_DIR) / "tests" / "integration" / "mavlink" / "decode_mavlink.js";

std::string node_on_path() {
  const char* path = std::getenv("PATH");
  std::string dirs = path != nullptr ? path : "";
  std::size_t at = 0;
  while (at <= dirs.size()) {
    const std::size_t end = std::min(dirs.find(':', at), dirs.size());
    const fs::path candidate = fs::path(dirs.substr(at, end - at)) / "node";
    if (end > at && access(candidate.c_str(), X_OK) == 0) return candidate.string();
    at = end + 1;
  }
  return "";
}

// A float field as node printed it (numbers, or "NaN" / "Infinity" as strings).
float as_float(const json& v) {
  if (v.is_string()) return std::strtof(v.get<std::string>().c_str(), nullptr);
  return static_cast<float>(v.get<double>());
}

class NodeMavlink : public ::testing::Test {
 protected:
  void SetUp() override {
    node_ = node_on_path();
    if (node_.empty()) GTEST_SKIP() << "node is not on PATH: the node-mavlink decode test cannot run";
    if (!fs::exists(kNodeModules / "node-mavlink" / "package.json")) {
      GTEST_SKIP() << kNodeModules.string() << "/node-mavlink is absent: run toolchain/run setup";
    }
    dir_ = fs::temp_directory_path() / ("cairn_mavlink_" + std::to_string(getpid()) + "_" +
                                        ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override {
    if (!dir_.empty() && !HasFailure() && std::getenv("CAIRN_FSW_TEST_KEEP") == nullptr) fs::remove_all(dir_);
  }

  // node-mavlink's verdict on each datagram and its decoded fields (decode_mavlink.js).
  json decode(const std::vector<Bytes>& datagrams) {
    const fs::path in = dir_ / "frames.bin";
    const fs::path out = dir_ / "decoded.json";
    {
      std::ofstream f(in, std::ios::binary);
      for (const Bytes& d : datagrams) {
        const std::uint8_t n[2] = {static_cast<std::uint8_t>(d.size() & 0xFF),
                                   static_cast<std::uint8_t>(d.size() >> 8)};
        f.write(reinterpret_cast<const char*>(n), 2);
        f.write(reinterpret_cast<const char*>(d.data()), static_cast<std::streamsize>(d.size()));
      }
    }
    test::Subprocess node({node_, kScript.string(), kNodeModules.string(), in.string(), out.string()},
                          (dir_ / "node_stdout.txt").string());
    EXPECT_TRUE(node.ok());
    EXPECT_EQ(node.wait(60000), 0) << node.stderr_text();
    std::ifstream f(out);
    json j;
    if (f) f >> j;
    EXPECT_EQ(j["frames"].size(), datagrams.size());
    return j;
  }

  // One cairn-fsw fast replay of `recording` with --mavlink, its frames decoded and checked.
  void replay_and_check(const fs::path& recording, bool dead_reckoning);

  std::string node_;
  fs::path dir_;
};

Bytes frame_of(FrameEncoder& encoder, const auto& message) {
  std::array<std::uint8_t, kMaxFrameSize> out{};
  const Result<std::size_t> n = encoder.encode(message, out);
  EXPECT_TRUE(n.ok());
  return Bytes(out.begin(), out.begin() + static_cast<std::ptrdiff_t>(n.value_or(0)));
}

// Every field a different value, none zero, so that a field read from the wrong offset shows.
Odometry distinct_odometry() {
  Odometry o;
  o.time_usec = 0x0102030405060708ULL;
  o.frame_id = kMavFrameLocalFrd;
  o.child_frame_id = kMavFrameBodyFrd;
  o.position = {1.25F, -2.5F, 3.75F};
  o.q = {0.5F, -0.5F, 0.25F, -0.625F};
  o.velocity = {0.375F, -0.125F, 0.0625F};
  o.angular_rate = {-0.03125F, 0.015625F, -0.1F};
  for (std::size_t i = 0; i < 21; ++i) {
    o.pose_covariance[i] = 0.125F * static_cast<float>(i + 1);
    o.velocity_covariance[i] = -0.0625F * static_cast<float>(i + 1);
  }
  o.reset_counter = 7;
  o.estimator_type = kMavEstimatorTypeVio;
  o.quality = 42;
  return o;
}

void expect_odometry(const json& f, const Odometry& o) {
  EXPECT_EQ(f["time_usec"], std::to_string(o.time_usec));
  EXPECT_EQ(f["frame_id"], o.frame_id);
  EXPECT_EQ(f["child_frame_id"], o.child_frame_id);
  EXPECT_EQ(as_float(f["x"]), o.position[0]);
  EXPECT_EQ(as_float(f["y"]), o.position[1]);
  EXPECT_EQ(as_float(f["z"]), o.position[2]);
  for (std::size_t i = 0; i < 4; ++i) EXPECT_EQ(as_float(f["q"][i]), o.q[i]) << "q[" << i << "]";
  EXPECT_EQ(as_float(f["vx"]), o.velocity[0]);
  EXPECT_EQ(as_float(f["vy"]), o.velocity[1]);
  EXPECT_EQ(as_float(f["vz"]), o.velocity[2]);
  EXPECT_EQ(as_float(f["rollspeed"]), o.angular_rate[0]);
  EXPECT_EQ(as_float(f["pitchspeed"]), o.angular_rate[1]);
  EXPECT_EQ(as_float(f["yawspeed"]), o.angular_rate[2]);
  for (std::size_t i = 0; i < 21; ++i) {
    EXPECT_EQ(as_float(f["pose_covariance"][i]), o.pose_covariance[i]) << "pose_covariance[" << i << "]";
    EXPECT_EQ(as_float(f["velocity_covariance"][i]), o.velocity_covariance[i]) << "velocity_covariance[" << i << "]";
  }
  EXPECT_EQ(f["reset_counter"], o.reset_counter);
  EXPECT_EQ(f["estimator_type"], o.estimator_type);
  EXPECT_EQ(f["quality"], o.quality);
}

TEST_F(NodeMavlink, DecodesEveryFieldOfCairnsFramesToTheValuesEncoded) {
  FrameEncoder encoder(42, kMavCompIdVisualInertialOdometry);
  Heartbeat h;
  h.custom_mode = 0x01020304;
  h.base_mode = 0x51;
  h.system_status = kMavStateActive;
  const Odometry full = distinct_odometry();
  Odometry failed = full;
  failed.quality = -1;
  Odometry truncated = full;  // the three extensions zero: cut from the wire, restored as 0 by the decoder
  truncated.reset_counter = 0;
  truncated.estimator_type = 0;
  truncated.quality = 0;
  truncated.velocity_covariance[20] = 0.0F;
  const json j = decode({frame_of(encoder, h), frame_of(encoder, full), frame_of(encoder, failed),
                         frame_of(encoder, truncated)});
  ASSERT_EQ(j["frames"].size(), 4u);
  EXPECT_EQ(j["crc_extra"]["HEARTBEAT"], kHeartbeatInfo.crc_extra);
  EXPECT_EQ(j["crc_extra"]["ODOMETRY"], kOdometryInfo.crc_extra);
  for (std::size_t i = 0; i < 4; ++i) {
    const json& f = j["frames"][i];
    EXPECT_EQ(f["verdict"], "valid") << i;
    EXPECT_TRUE(f["length_ok"].get<bool>()) << i;
    EXPECT_EQ(f["header"]["seq"], i);
    EXPECT_EQ(f["header"]["sysid"], 42);
    EXPECT_EQ(f["header"]["compid"], kMavCompIdVisualInertialOdometry);
    EXPECT_EQ(f["header"]["incompat_flags"], 0);
    EXPECT_EQ(f["header"]["compat_flags"], 0);
  }
  EXPECT_EQ(j["stream"]["valid"], 4);
  EXPECT_EQ(j["stream"]["invalid"], 0);

  const json& hb = j["frames"][0];
  EXPECT_EQ(hb["message"], "HEARTBEAT");
  EXPECT_EQ(hb["fields"]["custom_mode"], h.custom_mode);
  EXPECT_EQ(hb["fields"]["type"], kMavTypeOnboardController);
  EXPECT_EQ(hb["fields"]["autopilot"], kMavAutopilotInvalid);
  EXPECT_EQ(hb["fields"]["base_mode"], 0x51);
  EXPECT_EQ(hb["fields"]["system_status"], kMavStateActive);
  EXPECT_EQ(hb["fields"]["mavlink_version"], kMavlinkVersion);
  EXPECT_EQ(j["frames"][1]["message"], "ODOMETRY");
  expect_odometry(j["frames"][1]["fields"], full);
  expect_odometry(j["frames"][2]["fields"], failed);
  EXPECT_LT(j["frames"][3]["header"]["length"].get<int>(), kOdometryInfo.payload_size);
  expect_odometry(j["frames"][3]["fields"], truncated);
}

TEST_F(NodeMavlink, RefusesAFrameWithAFlippedBitOrSealedWithAnotherCrcExtra) {
  FrameEncoder encoder(1, 1);
  const Bytes good = frame_of(encoder, distinct_odometry());
  Bytes flipped = frame_of(encoder, distinct_odometry());
  flipped[kHeaderSize + 9] ^= 0x10;  // a bit of x
  Bytes other_extra = frame_of(encoder, distinct_odometry());
  const std::size_t body = other_extra.size() - kChecksumSize;
  std::uint16_t crc = crc_mcrf4xx(std::span<const std::uint8_t>(other_extra.data() + 1, body - 1));
  const std::uint8_t wrong = static_cast<std::uint8_t>(kOdometryInfo.crc_extra + 1);
  crc = crc_mcrf4xx(std::span<const std::uint8_t>(&wrong, 1), crc);
  other_extra[body] = static_cast<std::uint8_t>(crc & 0xFF);
  other_extra[body + 1] = static_cast<std::uint8_t>(crc >> 8);
  const json j = decode({good, flipped, other_extra});
  ASSERT_EQ(j["frames"].size(), 3u);
  EXPECT_EQ(j["frames"][0]["verdict"], "valid");
  EXPECT_EQ(j["frames"][1]["verdict"], "invalid");
  EXPECT_EQ(j["frames"][2]["verdict"], "invalid");
  EXPECT_EQ(j["stream"]["valid"], 1);
  EXPECT_EQ(j["stream"]["invalid"], 2);
}

// ---- a cairn-fsw replay ------------------------------------------------------------------------------------

// Two loopback UDP sockets read on a thread while cairn-fsw runs: the CCSDS telemetry and the MAVLink output.
class Capture {
 public:
  Capture() {
    for (int i = 0; i < 2; ++i) {
      fd_[i] = socket(AF_INET, SOCK_DGRAM, 0);
      sockaddr_in a{};
      a.sin_family = AF_INET;
      a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
      socklen_t n = sizeof a;
      if (fd_[i] < 0 || bind(fd_[i], reinterpret_cast<sockaddr*>(&a), sizeof a) != 0 ||
          getsockname(fd_[i], reinterpret_cast<sockaddr*>(&a), &n) != 0) {
        return;
      }
      port_[i] = ntohs(a.sin_port);
    }
    reader_ = std::thread([this] { read(); });
  }
  ~Capture() {
    stop();
    for (const int fd : fd_) {
      if (fd >= 0) close(fd);
    }
  }
  [[nodiscard]] std::uint16_t ccsds_port() const { return port_[0]; }
  [[nodiscard]] std::uint16_t mavlink_port() const { return port_[1]; }
  // Stops after the datagrams still in flight have landed.
  void stop() {
    if (!reader_.joinable()) return;
    usleep(300'000);
    stop_ = true;
    reader_.join();
  }
  std::vector<Bytes> ccsds, mavlink;

 private:
  void read() {
    pollfd p[2] = {{fd_[0], POLLIN, 0}, {fd_[1], POLLIN, 0}};
    std::array<std::uint8_t, 2048> b{};
    while (!stop_) {
      if (poll(p, 2, 50) <= 0) continue;
      for (int i = 0; i < 2; ++i) {
        if ((p[i].revents & POLLIN) == 0) continue;
        const ssize_t n = recv(fd_[i], b.data(), b.size(), 0);
        if (n > 0) (i == 0 ? ccsds : mavlink).emplace_back(b.begin(), b.begin() + n);
      }
    }
  }
  int fd_[2] = {-1, -1};
  std::uint16_t port_[2] = {0, 0};
  std::atomic<bool> stop_{false};
  std::thread reader_;
};

std::string read_text(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

std::uint64_t counter(const std::string& err, const std::string& key) {
  std::smatch m;
  if (!std::regex_search(err, m, std::regex(key + R"(=(\d+))"))) return ~0ULL;
  return std::stoull(m[1]);
}

double median(std::vector<double> v) {
  if (v.empty()) return NAN;
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2), v.end());
  return v[v.size() / 2];
}

// What docs/mavlink.md says quality is, from the pose packet's mode and flags.
int expected_quality(const PoseTelemetry& p) {
  switch (p.mode) {
    case EstimatorMode::kFault: return -1;
    case EstimatorMode::kTracking: return 100;
    case EstimatorMode::kDeadReckoning: return (p.flags & pose_flags::kOdometryUsed) != 0 ? 50 : 10;
    default: return 0;
  }
}

// Two replays: with vision (the test recording's synthetic images pull the estimate off the wheels' path, so only
// the CCSDS comparison holds there), and dead reckoning, whose estimate is the recording's motion.
TEST_F(NodeMavlink, ACairnFswReplaysFramesPassTheCrcAndCarryItsPosesInMavlinksFrames) {
  test::TestRecordingOptions o;
  o.duration_s = 4.0;  // the rover drives forward at 0.5 m/s, turning left at 0.1 rad/s
  const fs::path recording = dir_ / "recording";
  ASSERT_EQ(test::write_test_recording(recording, o), "");
  for (const bool dead_reckoning : {false, true}) {
    SCOPED_TRACE(dead_reckoning ? "dead reckoning" : "vision");
    replay_and_check(recording, dead_reckoning);
  }
}

void NodeMavlink::replay_and_check(const fs::path& recording, bool dead_reckoning) {
  // The configured section (ids) with its destination overridden by --mavlink.
  std::string config = read_text(fs::path(CAIRN_SOURCE_DIR) / "config" / "rover.yaml");
  const std::string anchor = "\ntelemetry:\n";
  const auto at = config.find(anchor);
  ASSERT_NE(at, std::string::npos);
  config.insert(at + anchor.size(), "  mavlink: {destination: \"127.0.0.1:9\", system_id: 42, component_id: 191}\n");
  fs::copy_file(fs::path(CAIRN_SOURCE_DIR) / "config" / "rover.dbc", dir_ / "rover.dbc",
                fs::copy_options::overwrite_existing);
  std::ofstream(dir_ / "rover.yaml") << config;

  Capture capture;
  ASSERT_NE(capture.ccsds_port(), 0);
  ASSERT_NE(capture.mavlink_port(), 0);
  std::vector<std::string> argv{CAIRN_FSW_EXE, "--config", (dir_ / "rover.yaml").string(), "--replay",
                                recording.string(), "--telemetry", "127.0.0.1:" + std::to_string(capture.ccsds_port()),
                                "--mavlink", "127.0.0.1:" + std::to_string(capture.mavlink_port())};
  if (dead_reckoning) argv.emplace_back("--dead-reckoning");
  test::Subprocess fsw(argv, (dir_ / "fsw_stdout.txt").string());
  ASSERT_TRUE(fsw.ok());
  ASSERT_EQ(fsw.wait(120000), 0) << fsw.stderr_text();
  capture.stop();
  const std::string err = fsw.stderr_text();
  EXPECT_NE(err.find(", 0 heap allocations after init"), std::string::npos) << err;
  EXPECT_EQ(err.find("the heap counter is not active"), std::string::npos) << err;
  EXPECT_EQ(counter(err, "send_failures"), 0u) << err;

  std::vector<PoseTelemetry> poses;
  for (const Bytes& d : capture.ccsds) {
    DecodedPacket p;
    DecodeError e{};
    ASSERT_EQ(decode_packet(d, p, e), Status::kOk) << to_string(e);
    if (p.apid == Apid::kPose) poses.push_back(p.pose);
  }
  const json j = decode(capture.mavlink);
  EXPECT_EQ(j["stream"]["valid"], capture.mavlink.size());
  EXPECT_EQ(j["stream"]["invalid"], 0);
  EXPECT_EQ(j["stream"]["unknown"], 0);

  std::vector<json> odometry;
  std::size_t heartbeats = 0;
  for (std::size_t i = 0; i < j["frames"].size(); ++i) {
    const json& f = j["frames"][i];
    ASSERT_EQ(f["verdict"], "valid") << "frame " << i << ": " << f.dump();
    ASSERT_TRUE(f["length_ok"].get<bool>()) << i;
    EXPECT_EQ(f["header"]["seq"], i % 256) << "one sequence over both messages, none lost";
    EXPECT_EQ(f["header"]["sysid"], 42);
    EXPECT_EQ(f["header"]["compid"], 191);
    if (f["message"] == "HEARTBEAT") {
      ++heartbeats;
      EXPECT_EQ(f["fields"]["type"], kMavTypeOnboardController);
      EXPECT_EQ(f["fields"]["autopilot"], kMavAutopilotInvalid);
      EXPECT_EQ(f["fields"]["mavlink_version"], kMavlinkVersion);
      const int status = f["fields"]["system_status"].get<int>();
      EXPECT_TRUE(status == kMavStateStandby || status == kMavStateActive) << status;
    } else {
      ASSERT_EQ(f["message"], "ODOMETRY");
      odometry.push_back(f["fields"]);
    }
  }
  // 4 s of replay: a heartbeat a second; an ODOMETRY beside every pose packet (10 Hz and the final one).
  EXPECT_EQ(heartbeats, counter(err, "heartbeats"));
  EXPECT_GE(heartbeats, 4u);
  EXPECT_LE(heartbeats, 6u);
  EXPECT_EQ(odometry.size(), counter(err, "odometry"));
  ASSERT_EQ(odometry.size(), poses.size()) << "every pose packet and every ODOMETRY frame arrived";
  ASSERT_GE(poses.size(), 40u);

  const Eigen::Matrix3d s = Eigen::Vector3d(1.0, -1.0, -1.0).asDiagonal();
  const double sign[6] = {1, -1, -1, 1, -1, -1};  // FLU -> FRD for x y z roll pitch yaw
  std::vector<double> vx, vy, vz, yawspeed;
  for (std::size_t k = 0; k < poses.size(); ++k) {
    const PoseTelemetry& p = poses[k];
    const json& m = odometry[k];
    SCOPED_TRACE("pose " + std::to_string(k));
    const double t_us = static_cast<double>(p.time.ns) * 1e-3;
    EXPECT_NEAR(std::stod(m["time_usec"].get<std::string>()), t_us, 1.0);
    EXPECT_EQ(m["frame_id"], kMavFrameLocalFrd);
    EXPECT_EQ(m["child_frame_id"], kMavFrameBodyFrd);
    EXPECT_EQ(as_float(m["x"]), static_cast<float>(p.position[0]));
    EXPECT_EQ(as_float(m["y"]), static_cast<float>(-p.position[1]));
    EXPECT_EQ(as_float(m["z"]), static_cast<float>(-p.position[2]));
    const double q[4] = {p.quaternion[0], p.quaternion[1], -p.quaternion[2], -p.quaternion[3]};
    for (int i = 0; i < 4; ++i) EXPECT_NEAR(as_float(m["q"][i]), q[i], 2e-7) << "q[" << i << "]";
    const Eigen::Quaterniond r(p.quaternion[0], p.quaternion[1], p.quaternion[2], p.quaternion[3]);
    const Eigen::Vector3d v_body = s * (r.normalized().toRotationMatrix().transpose() *
                                        Eigen::Vector3d(p.velocity[0], p.velocity[1], p.velocity[2]));
    EXPECT_NEAR(as_float(m["vx"]), v_body.x(), 1e-5);
    EXPECT_NEAR(as_float(m["vy"]), v_body.y(), 1e-5);
    EXPECT_NEAR(as_float(m["vz"]), v_body.z(), 1e-5);
    for (std::size_t row = 0; row < 6; ++row) {
      for (std::size_t col = row; col < 6; ++col) {
        const std::size_t i = upper_triangle_index(row, col);
        const double expected = sign[row] * sign[col] * static_cast<double>(p.covariance[i]);
        EXPECT_NEAR(as_float(m["pose_covariance"][i]), expected, 1e-6 * std::abs(expected) + 1e-12)
            << "pose_covariance (" << row << ", " << col << ")";
      }
    }
    const float v0 = as_float(m["velocity_covariance"][0]);
    EXPECT_TRUE(std::isfinite(v0) && v0 >= 0.0F) << v0;
    EXPECT_EQ(m["estimator_type"], kMavEstimatorTypeVio);
    EXPECT_EQ(m["quality"], expected_quality(p));
    if (p.time.ns - poses.front().time.ns > 1'000'000'000) {  // past the start-up second
      vx.push_back(as_float(m["vx"]));
      vy.push_back(as_float(m["vy"]));
      vz.push_back(as_float(m["vz"]));
      yawspeed.push_back(as_float(m["yawspeed"]));
    }
  }
  // The recording's motion in MAVLink's frames: forward, no sideways or vertical speed, a turn of −0.1 rad/s
  // about z-down (left), and the rover ends to the left of its start, which is −y in LOCAL_FRD.
  if (dead_reckoning) {
    EXPECT_NEAR(median(vx), 0.5, 0.05);
    EXPECT_NEAR(median(vy), 0.0, 0.05);
    EXPECT_NEAR(median(vz), 0.0, 0.05);
    EXPECT_NEAR(median(yawspeed), -0.1, 0.02);
    EXPECT_LT(as_float(odometry.back()["y"]), -0.2F);
    EXPECT_EQ(odometry.back()["quality"], 50);
  }
  // The reset counter: relocalisations that moved the pose and integrity resets, as the exit lines count them.
  const std::uint64_t resets = counter(err, "relocalisations") + counter(err, "resets");
  EXPECT_EQ(odometry.back()["reset_counter"], resets & 0xFF) << err;
}

}  // namespace
}  // namespace cairn::telemetry::mavlink
