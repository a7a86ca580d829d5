// cairn-fsw end to end, as child processes: configuration errors, a missing recording, a recording written here
// replayed fast -> UDP -> cairn-ground (packets, CRC errors, overruns, heap allocations after init), byte-identical
// telemetry of two fast replays, the unreachable-destination degraded mode, and the map output.
#include <gtest/gtest.h>
#include <signal.h>
#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <regex>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "cairn/telemetry/decoder.hpp"
#include "subprocess.hpp"
#include "test_recording.hpp"

namespace cairn::test {
namespace {

namespace fs = std::filesystem;

constexpr int kWaitMs = 120000;

std::string read_text(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

// Splits a cairn-ground --raw capture (datagrams back to back, each one CCSDS packet) into decoded packets.
std::vector<telemetry::DecodedPacket> decode_capture(const std::string& raw) {
  std::vector<telemetry::DecodedPacket> out;
  std::size_t at = 0;
  while (at + 6 <= raw.size()) {
    const auto* bytes = reinterpret_cast<const std::uint8_t*>(raw.data() + at);
    const std::size_t size = 7 + ((static_cast<std::size_t>(bytes[4]) << 8) | bytes[5]);  // header + length + 1
    if (at + size > raw.size()) break;
    telemetry::DecodedPacket p;
    telemetry::DecodeError e{};
    EXPECT_EQ(telemetry::decode_packet(std::span<const std::uint8_t>(bytes, size), p, e), Status::kOk)
        << telemetry::to_string(e);
    out.push_back(p);
    at += size;
  }
  EXPECT_EQ(at, raw.size()) << "the capture ends inside a packet";
  return out;
}

class CairnFsw : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("cairn_fsw_" + std::to_string(getpid()) + "_" +
                                        ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  // A failed test keeps its directory for a look, and so does every test with CAIRN_FSW_TEST_KEEP set.
  void TearDown() override {
    if (!HasFailure() && std::getenv("CAIRN_FSW_TEST_KEEP") == nullptr) fs::remove_all(dir_);
  }

  // The default configuration with `edit` applied (a line replaced), written next to a copy of the DBC.
  fs::path config(const std::string& from = "", const std::string& to = "") {
    std::string text = read_text(fs::path(CAIRN_SOURCE_DIR) / "config" / "rover.yaml");
    if (!from.empty()) {
      const auto at = text.find(from);
      EXPECT_NE(at, std::string::npos) << from;
      if (at != std::string::npos) text.replace(at, from.size(), to);
    }
    fs::copy_file(fs::path(CAIRN_SOURCE_DIR) / "config" / "rover.dbc", dir_ / "rover.dbc",
                  fs::copy_options::overwrite_existing);
    const fs::path p = dir_ / "rover.yaml";
    std::ofstream(p) << text;
    return p;
  }

  int run_fsw(const std::vector<std::string>& args, std::string& err) {
    std::vector<std::string> argv{CAIRN_FSW_EXE};
    argv.insert(argv.end(), args.begin(), args.end());
    Subprocess fsw(argv, (dir_ / "fsw_stdout.txt").string());
    EXPECT_TRUE(fsw.ok());
    const int code = fsw.wait(kWaitMs);
    err = fsw.stderr_text();
    return code;
  }

  // Starts cairn-ground on an ephemeral port with --summary (and --raw when given); returns the port.
  std::uint16_t start_ground(const std::string& tag, const std::string& raw = "") {
    std::vector<std::string> argv{CAIRN_GROUND_EXE, "--listen", "127.0.0.1:0", "--summary",
                                  (dir_ / (tag + "_summary.json")).string()};
    if (!raw.empty()) {
      argv.push_back("--raw");
      argv.push_back(raw);
    }
    ground_ = std::make_unique<Subprocess>(argv, (dir_ / (tag + "_ground.txt")).string());
    if (!ground_->ok()) return 0;
    const std::string line = ground_->wait_for_stderr_line("listening on", 20000);
    const auto colon = line.rfind(':');
    return colon == std::string::npos ? 0 : static_cast<std::uint16_t>(std::stoi(line.substr(colon + 1)));
  }

  nlohmann::json stop_ground(const std::string& tag) {
    usleep(300'000);  // let the last datagrams land before the stop
    kill(ground_->pid(), SIGINT);
    EXPECT_EQ(ground_->wait(20000), 0) << ground_->stderr_text();
    std::ifstream in(dir_ / (tag + "_summary.json"));
    nlohmann::json j;
    if (in) in >> j;
    return j;
  }

  fs::path recording(const TestRecordingOptions& o = {}) {
    const fs::path r = dir_ / "recording";
    const std::string e = write_test_recording(r, o);
    EXPECT_EQ(e, "");
    return r;
  }

  // One fast replay of `r` with `c` (and the fault plan `faults`, if given) into a cairn-ground of its own, its
  // raw capture decoded. Every pose on the way must be finite.
  struct FlightRun {
    std::string err;                                // cairn-fsw's stderr
    nlohmann::json summary;                         // cairn-ground's
    std::vector<telemetry::DecodedPacket> packets;  // the capture, in arrival order
    telemetry::PoseTelemetry last{};                // the last pose
    int poses = 0;
  };
  FlightRun fly(const std::string& tag, const fs::path& c, const fs::path& r, const fs::path& faults = {}) {
    FlightRun run;
    const fs::path raw_path = dir_ / (tag + ".bin");
    const std::uint16_t port = start_ground(tag, raw_path.string());
    EXPECT_NE(port, 0) << tag;
    if (port == 0) return run;
    std::vector<std::string> args{"--config", c.string(), "--replay", r.string(), "--telemetry",
                                  "127.0.0.1:" + std::to_string(port)};
    if (!faults.empty()) {
      args.push_back("--faults");
      args.push_back(faults.string());
    }
    EXPECT_EQ(run_fsw(args, run.err), 0) << tag << ": " << run.err;
    run.summary = stop_ground(tag);
    run.packets = decode_capture(read_text(raw_path));
    for (const auto& p : run.packets) {
      if (p.apid != telemetry::Apid::kPose) continue;
      for (double v : p.pose.position) EXPECT_TRUE(std::isfinite(v)) << tag;
      for (double v : p.pose.quaternion) EXPECT_TRUE(std::isfinite(v)) << tag;
      for (float v : p.pose.covariance) EXPECT_TRUE(std::isfinite(v)) << tag;
      run.last = p.pose;
      ++run.poses;
    }
    return run;
  }
  // How far apart two runs end, in the plane.
  static double end_distance(const FlightRun& a, const FlightRun& b) {
    return std::hypot(a.last.position[0] - b.last.position[0], a.last.position[1] - b.last.position[1]);
  }

  fs::path dir_;
  std::unique_ptr<Subprocess> ground_;
};

TEST_F(CairnFsw, AValueOutOfRangeStopsTheStartWithTheFileLineKeyAndExpectedRange) {
  const fs::path c = config("wheel_radius_m: 0.15", "wheel_radius_m: -0.15");
  std::string err;
  EXPECT_EQ(run_fsw({"--config", c.string(), "--replay", dir_.string()}, err), 1);
  EXPECT_NE(err.find(c.string() + ":8: rover.wheel_radius_m: expected a number in [0.01, 5], got -0.15"),
            std::string::npos)
      << err;
}

TEST_F(CairnFsw, AnUnknownKeyIsAnErrorAtItsOwnLine) {
  const fs::path c = config("  track_width_m: 0.60", "  track_width_m: 0.60\n  trak_width_m: 0.60");
  std::string err;
  EXPECT_EQ(run_fsw({"--config", c.string()}, err), 1);
  EXPECT_NE(err.find(c.string() + ":10: rover.trak_width_m: unknown key"), std::string::npos) << err;
}

TEST_F(CairnFsw, AMissingConfigurationFileOrRecordingIsAClearErrorWithANonZeroExit) {
  std::string err;
  EXPECT_EQ(run_fsw({"--config", (dir_ / "absent.yaml").string()}, err), 1);
  EXPECT_NE(err.find("absent.yaml: cannot read the configuration file"), std::string::npos) << err;
  const fs::path c = config();
  EXPECT_EQ(run_fsw({"--config", c.string(), "--replay", (dir_ / "no-such-recording").string()}, err), 1);
  EXPECT_NE(err.find("no-such-recording: no such recording directory"), std::string::npos) << err;
  fs::create_directories(dir_ / "empty");
  EXPECT_EQ(run_fsw({"--config", c.string(), "--replay", (dir_ / "empty").string()}, err), 1);
  EXPECT_NE(err.find("not a recording"), std::string::npos) << err;
  EXPECT_EQ(run_fsw({"--config", c.string(), "--replay", dir_.string(), "--telemetry", "localhost"}, err), 2);
  EXPECT_NE(err.find("telemetry destination 'localhost'"), std::string::npos) << err;
  EXPECT_EQ(run_fsw({"--config", c.string(), "--replay", dir_.string(), "--mavlink", "127.0.0.1"}, err), 2);
  EXPECT_NE(err.find("MAVLink destination '127.0.0.1'"), std::string::npos) << err;
  EXPECT_EQ(run_fsw({"--config", c.string(), "--frobnicate"}, err), 2);
  EXPECT_NE(err.find("unknown argument '--frobnicate'"), std::string::npos) << err;
}

TEST_F(CairnFsw, AReplayTakesTheRecordingsCameraCalibrationAndAWrongImageSizeStopsTheStart) {
  const fs::path c = config();
  const fs::path r = recording();
  const std::string base = read_text(r / "recording.yaml");
  auto with_camera = [&](const std::string& size) {
    std::ofstream(r / "recording.yaml")
        << base << "cameras:\n  camera0:\n    directory: camera0\n    image_size: " << size
        << "\n    rate_hz: 15\n    lens:\n      model: omni\n      intrinsics: [330, 330, 319.5, 239.5]\n"
           "      xi: 1.2\n      distortion_model: none\n      distortion: []\n"
           "    T_body_camera: [0, -0.3420201, 0.9396926, 0.30, -1, 0, 0, 0, 0, -0.9396926, -0.3420201, 0.85, 0, 0, 0, 1]\n";
  };
  std::string err;
  EXPECT_EQ(run_fsw({"--config", c.string(), "--replay", r.string(), "--telemetry", "127.0.0.1:9"}, err), 0) << err;
  EXPECT_EQ(err.find("camera calibration from"), std::string::npos) << "no cameras block: the configuration's camera";
  with_camera("[640, 480]");
  EXPECT_EQ(run_fsw({"--config", c.string(), "--replay", r.string(), "--telemetry", "127.0.0.1:9"}, err), 0) << err;
  EXPECT_NE(err.find("camera calibration from " + (r / "recording.yaml").string()), std::string::npos) << err;
  with_camera("[752, 480]");
  EXPECT_EQ(run_fsw({"--config", c.string(), "--replay", r.string(), "--telemetry", "127.0.0.1:9"}, err), 1);
  EXPECT_NE(err.find("cameras.camera0.image_size: expected the configuration's camera size 640 x 480"),
            std::string::npos) << err;
}

TEST_F(CairnFsw, AnUnknownCameraDriverIsRefusedAtItsLine) {
  const fs::path c = config("  driver: v4l2", "  driver: gige");
  std::string err;
  EXPECT_EQ(run_fsw({"--config", c.string()}, err), 1);
  EXPECT_NE(err.find("camera.driver: expected one of {v4l2, aravis, replay}, got 'gige'"), std::string::npos) << err;
}

TEST_F(CairnFsw, AFastReplayReachesTheGroundWithNoCrcErrorsNoOverrunsAndNoHeapAfterInit) {
  const fs::path c = config();
  const fs::path r = recording();
  const std::uint16_t port = start_ground("a");
  ASSERT_NE(port, 0);
  std::string err;
  ASSERT_EQ(run_fsw({"--config", c.string(), "--replay", r.string(), "--telemetry",
                     "127.0.0.1:" + std::to_string(port)},
                    err),
            0)
      << err;
  const nlohmann::json s = stop_ground("a");
  // 2 s of recording, poses at 10 Hz: 20 scheduled plus the final one; health at 1 Hz plus the final one.
  EXPECT_GE(s["apid"]["pose"]["packets"].get<int>(), 20) << s.dump(2);
  EXPECT_GE(s["apid"]["health"]["packets"].get<int>(), 2) << s.dump(2);
  EXPECT_EQ(s["crc_errors"], 0);
  EXPECT_EQ(s["sequence_gaps"], 0);
  EXPECT_EQ(s["overruns"], 0);
  EXPECT_EQ(s["slips"], 0);
  EXPECT_EQ(s["heap_allocs_after_init"], 0) << err;
  // The summary line: every camera frame was estimated, every CAN frame read.
  std::smatch m;
  ASSERT_TRUE(std::regex_search(err, m, std::regex(R"((\d+) camera frames \((\d+) estimated, (\d+) dropped\), (\d+) CAN frames)")))
      << err;
  EXPECT_EQ(m[1], "30");
  EXPECT_EQ(m[2], "30");
  EXPECT_EQ(m[3], "0");
  EXPECT_EQ(m[4], std::to_string(201 + 401));  // 100 Hz wheels + 200 Hz gyro over 2 s, both ends included
  EXPECT_NE(err.find(", 0 heap allocations after init"), std::string::npos) << err;
  // The 0 above means something only while the counter intercepts the allocations.
  EXPECT_EQ(err.find("the heap counter is not active"), std::string::npos) << err;
}

TEST_F(CairnFsw, TheMapGoesDownOnceASecondInCompleteChunkedSnapshotsOfTheLandmarksInTheState) {
  TestRecordingOptions o;
  o.duration_s = 4.0;
  const FlightRun run = fly("map", config(), recording(o));
  std::map<std::uint32_t, std::vector<telemetry::MapTelemetry>> snapshots;
  std::vector<telemetry::HealthTelemetry> health;
  for (const auto& p : run.packets) {
    if (p.apid == telemetry::Apid::kMap) snapshots[p.map.snapshot].push_back(p.map);
    if (p.apid == telemetry::Apid::kHealth) health.push_back(p.health);
  }
  // One snapshot a second of the 4-s run (the first at the first telemetry run), each chunk in order, none lost;
  // the last one may be cut short by the end of the run.
  ASSERT_GE(snapshots.size(), 4u);
  ASSERT_LE(snapshots.size(), 5u);
  std::size_t largest = 0;
  for (const auto& [id, chunks] : snapshots) {
    ASSERT_FALSE(chunks.empty());
    const std::uint16_t count = chunks.front().chunk_count;
    if (id == snapshots.rbegin()->first && chunks.size() < count) continue;  // the run ended during the last one
    ASSERT_EQ(chunks.size(), count) << "snapshot " << id;
    std::set<std::uint32_t> ids;
    std::size_t entries = 0;
    for (std::size_t i = 0; i < chunks.size(); ++i) {
      EXPECT_EQ(chunks[i].chunk, i);
      EXPECT_EQ(chunks[i].chunk_count, count);
      for (std::size_t k = 0; k < chunks[i].entry_count; ++k) {
        ids.insert(chunks[i].entries[k].id);
        for (const float v : chunks[i].entries[k].position) EXPECT_TRUE(std::isfinite(v));
      }
      entries += chunks[i].entry_count;
    }
    EXPECT_EQ(entries, chunks.front().landmarks) << "snapshot " << id;
    EXPECT_EQ(ids.size(), entries) << "a landmark twice in snapshot " << id;
    largest = std::max(largest, entries);
  }
  // The map is the state's: about as large as the health packets' landmark counts say.
  std::size_t most_in_health = 0;
  for (const auto& h : health) {
    most_in_health = std::max<std::size_t>(
        most_in_health, h.landmarks_inverse_depth + h.landmarks_xyz + h.landmarks_rigid_body);
  }
  // (They are read at other times, so only roughly.)
  EXPECT_GT(largest, telemetry::kMapEntriesPerChunk) << "the drive's map needs more than one chunk";
  EXPECT_LE(largest, 2 * most_in_health);
  EXPECT_GE(2 * largest, most_in_health);
}

TEST_F(CairnFsw, TwoFastReplaysGiveByteIdenticalTelemetry) {
  const fs::path c = config();
  const fs::path r = recording();
  std::string raw[2];
  for (int run = 0; run < 2; ++run) {
    const std::string tag = "run" + std::to_string(run);
    const fs::path raw_path = dir_ / (tag + ".bin");
    const std::uint16_t port = start_ground(tag, raw_path.string());
    ASSERT_NE(port, 0);
    std::string err;
    ASSERT_EQ(run_fsw({"--config", c.string(), "--replay", r.string(), "--telemetry",
                       "127.0.0.1:" + std::to_string(port)},
                      err),
              0)
        << err;
    const nlohmann::json s = stop_ground(tag);
    EXPECT_EQ(s["sequence_gaps"], 0) << "a lost datagram would make the comparison meaningless";
    raw[run] = read_text(raw_path);
  }
  EXPECT_GT(raw[0].size(), 20u * 200u);
  EXPECT_TRUE(raw[0] == raw[1]) << "telemetry differs: " << raw[0].size() << " vs " << raw[1].size() << " bytes";
}

// The packets of a capture, each as its bytes (the capture is the datagrams one after the other).
std::vector<std::string> split_capture(const std::string& raw) {
  std::vector<std::string> out;
  std::size_t at = 0;
  while (at + 6 <= raw.size()) {
    const auto* bytes = reinterpret_cast<const std::uint8_t*>(raw.data() + at);
    const std::size_t size = 7 + ((static_cast<std::size_t>(bytes[4]) << 8) | bytes[5]);
    if (at + size > raw.size()) break;
    out.push_back(raw.substr(at, size));
    at += size;
  }
  return out;
}

// Logical time: the vision front end in a group of its own (rover.yaml) and every task in one group (no
// `groups`: the single executive) give byte-identical trajectories and telemetry. The health packets differ
// only in the rate-group block (one group against two), which the test checks for what it says.
TEST_F(CairnFsw, AFastReplayWithTwoRateGroupsIsByteIdenticalToTheSingleCoreSchedule) {
  const std::string text = read_text(fs::path(CAIRN_SOURCE_DIR) / "config" / "rover.yaml");
  const auto groups_at = text.find("\n  groups:\n");
  ASSERT_NE(groups_at, std::string::npos) << "config/rover.yaml has no executive.groups";
  const auto groups_end = text.find("\n\n", groups_at + 1);
  ASSERT_NE(groups_end, std::string::npos);
  const fs::path two = config();  // rover.yaml as it is, beside the DBC
  const fs::path one = dir_ / "rover_one_group.yaml";
  std::ofstream(one) << text.substr(0, groups_at) + text.substr(groups_end);
  TestRecordingOptions o;
  o.duration_s = 6.0;  // six health packets
  const fs::path r = recording(o);
  std::string raw[2];
  std::string trajectory[2];
  const fs::path configs[2] = {one, two};
  for (int run = 0; run < 2; ++run) {
    const std::string tag = run == 0 ? "one_group" : "two_groups";
    const fs::path raw_path = dir_ / (tag + ".bin");
    const fs::path tum = dir_ / (tag + ".tum");
    const std::uint16_t port = start_ground(tag, raw_path.string());
    ASSERT_NE(port, 0);
    std::string err;
    ASSERT_EQ(run_fsw({"--config", configs[run].string(), "--replay", r.string(), "--telemetry",
                       "127.0.0.1:" + std::to_string(port), "--trajectory", tum.string()},
                      err),
              0)
        << err;
    const nlohmann::json s = stop_ground(tag);
    EXPECT_EQ(s["sequence_gaps"], 0) << "a lost datagram would make the comparison meaningless";
    raw[run] = read_text(raw_path);
    trajectory[run] = read_text(tum);
  }
  EXPECT_GT(trajectory[0].size(), 1000u);
  EXPECT_TRUE(trajectory[0] == trajectory[1]) << "the trajectories differ";
  const std::vector<std::string> a = split_capture(raw[0]);
  const std::vector<std::string> b = split_capture(raw[1]);
  ASSERT_EQ(a.size(), b.size());
  ASSERT_GT(a.size(), 60u);
  constexpr std::size_t kGroupBlock = 472;  // docs/telemetry-icd.md §5: the rate groups from here to the CRC
  std::size_t health = 0;
  std::size_t differing = 0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    const bool is_health = a[i].size() == telemetry::kHealthPacketSize;
    if (!is_health) {
      differing += a[i] == b[i] ? 0 : 1;
      continue;
    }
    ++health;
    differing += a[i].compare(0, kGroupBlock, b[i], 0, kGroupBlock) == 0 ? 0 : 1;
    telemetry::DecodedPacket pa;
    telemetry::DecodedPacket pb;
    telemetry::DecodeError e{};
    ASSERT_EQ(telemetry::decode_packet(std::span(reinterpret_cast<const std::uint8_t*>(a[i].data()), a[i].size()), pa, e),
              Status::kOk);
    ASSERT_EQ(telemetry::decode_packet(std::span(reinterpret_cast<const std::uint8_t*>(b[i].data()), b[i].size()), pb, e),
              Status::kOk);
    EXPECT_EQ(pa.health.group_count, 1u);
    EXPECT_EQ(pb.health.group_count, 2u);
    EXPECT_EQ(pb.health.group_mode, telemetry::GroupMode::kOneThread);
    EXPECT_EQ(pa.health.groups[0].task_mask, 0x1Fu);
    EXPECT_EQ(pb.health.groups[0].task_mask, 0x02u) << "vision: camera_rx, slot 1";
    EXPECT_EQ(pb.health.groups[1].task_mask, 0x1Du);
    // The vision group has finished this frame when the main group's health task runs in it (the main group's
    // own record counts its frame at the end); the packet sent after the run finds both done.
    EXPECT_GE(pb.health.groups[0].frames, pa.health.groups[0].frames);
    EXPECT_LE(pb.health.groups[0].frames, pa.health.groups[0].frames + 1) << "(the last packet is sent after the run)";
    EXPECT_EQ(pb.health.groups[1].frames, pa.health.groups[0].frames);
  }
  EXPECT_GE(health, 6u);
  EXPECT_EQ(differing, 0u) << "packets differ between one and two rate groups";
}

TEST_F(CairnFsw, AnUnreachableDestinationIsADegradedModeNotAFailure) {
  const fs::path c = config();
  const fs::path r = recording();
  // A port nobody listens on: the kernel answers with ICMP port unreachable, sends then fail with ECONNREFUSED.
  std::string err;
  EXPECT_EQ(run_fsw({"--config", c.string(), "--replay", r.string(), "--telemetry", "127.0.0.1:9"}, err), 0) << err;
  std::smatch m;
  ASSERT_TRUE(std::regex_search(err, m, std::regex(R"(\((\d+) packets, (\d+) send failures\))"))) << err;
  EXPECT_GT(std::stoi(m[2]), 0) << err;
}

TEST_F(CairnFsw, DeadReckoningAndTheMapOutputAtExit) {
  const fs::path c = config();
  const fs::path r = recording();
  std::string err;
  const fs::path map = dir_ / "map.csv";
  ASSERT_EQ(run_fsw({"--config", c.string(), "--replay", r.string(), "--telemetry", "127.0.0.1:9", "--map-out",
                     map.string()},
                    err),
            0)
      << err;
  const std::string text = read_text(map);
  ASSERT_FALSE(text.empty()) << err;
  EXPECT_EQ(text.rfind("# id,type,x,y,z", 0), 0u);
  // Dead reckoning: no vision, so no landmark at all.
  const fs::path dr_map = dir_ / "dr_map.csv";
  ASSERT_EQ(run_fsw({"--config", c.string(), "--replay", r.string(), "--telemetry", "127.0.0.1:9", "--dead-reckoning",
                     "--map-out", dr_map.string()},
                    err),
            0)
      << err;
  std::istringstream lines(read_text(dr_map));
  int count = 0;
  for (std::string l; std::getline(lines, l);) count += l.empty() || l[0] == '#' ? 0 : 1;
  EXPECT_EQ(count, 0);
  EXPECT_NE(err.find("dead reckoning"), std::string::npos) << err;
}

TEST_F(CairnFsw, MaxDurationEndsTheRunEarly) {
  const fs::path c = config();
  TestRecordingOptions o;
  o.duration_s = 4.0;
  o.camera = false;
  const fs::path r = recording(o);
  std::string err;
  ASSERT_EQ(run_fsw({"--config", c.string(), "--replay", r.string(), "--telemetry", "127.0.0.1:9", "--max-duration",
                     "1"},
                    err),
            0)
      << err;
  std::smatch m;
  ASSERT_TRUE(std::regex_search(err, m, std::regex(R"((\d+) CAN frames)"))) << err;
  // 1 s of a 300 frame/s bus (the horizon delays nothing here: reception is not delayed).
  EXPECT_NEAR(std::stoi(m[1]), 300, 3) << err;
}

// APP-19: a run with every kind of injected fault keeps running and sending poses, flags what it lost while it
// lost it, counts the faults in health, and ends where the clean run ends.
TEST_F(CairnFsw, InjectedFaultsAreSurvivedFlaggedCountedAndRecoveredFrom) {
  const fs::path c = config();
  TestRecordingOptions o;
  o.duration_s = 12.0;
  o.camera_rate_hz = 5.0;
  const fs::path r = recording(o);
  const fs::path faults = dir_ / "faults.yaml";
  std::ofstream(faults) << "format: cairn-faults\nversion: 1\nseed: 11\n"
                           "can:\n  silence: [3, 1.5]\n  corrupt_checksum: 0.02\n  corrupt_counter: 0.01\n"
                           "  wrong_dlc: 0.01\n  unknown_id: 0.01\n  duplicate: 0.01\n  reorder: 0.01\n"
                           "camera:\n  black: [6, 1.5]\n  frozen: [9, 0.6]\n"
                           "link:\n  down: [8, 0.5]\n";
  // The same faults without the CAN silence: what corrupted frames, camera faults and a lost link cost alone.
  const fs::path no_silence = dir_ / "faults-no-silence.yaml";
  {
    std::string text = read_text(faults);
    text.replace(text.find("  silence: [3, 1.5]\n"), std::string("  silence: [3, 1.5]\n").size(), "");
    std::ofstream(no_silence) << text;
  }
  const FlightRun clean = fly("clean", c, r);
  const FlightRun faulty = fly("faulty", c, r, faults);
  const FlightRun faulty_no_silence = fly("faulty-no-silence", c, r, no_silence);
  ASSERT_FALSE(HasFailure());
  EXPECT_NE(faulty.err.find("injecting faults"), std::string::npos) << faulty.err;

  const auto rel = [](Timestamp t) { return t.seconds_f() - 1.0; };  // the test recording starts at 1 s
  int silent_poses = 0, silent_with_odometry = 0, later_with_odometry = 0;
  int black_poses = 0, black_with_vision = 0, vision_before = 0, vision_after = 0;
  std::uint32_t rejected = 0, send_failures = 0, last_flags = 0;
  int lost_health = 0;
  for (const auto& p : faulty.packets) {
    if (p.apid == telemetry::Apid::kHealth) {
      rejected = p.health.rejected_inputs;
      send_failures = p.health.udp_send_failures;
      last_flags = p.health.fault_flags;
      lost_health += (p.health.fault_flags & telemetry::fault_flags::kVisionLost) != 0 ? 1 : 0;
      EXPECT_EQ(p.health.heap_allocs_after_init, 0u);
      continue;
    }
    if (p.apid != telemetry::Apid::kPose) continue;
    const double t = rel(p.pose.time);
    const bool odometry = (p.pose.flags & telemetry::pose_flags::kOdometryUsed) != 0;
    const bool vision = (p.pose.flags & telemetry::pose_flags::kVisionUpdated) != 0;
    if (t > 3.3 && t < 4.4) {
      ++silent_poses;
      silent_with_odometry += odometry ? 1 : 0;
    }
    if (t > 5.0) later_with_odometry += odometry ? 1 : 0;
    if (t > 6.3 && t < 7.5) {
      ++black_poses;
      black_with_vision += vision ? 1 : 0;
    }
    if (t > 1.0 && t < 6.0) vision_before += vision ? 1 : 0;
    if (t > 7.8) vision_after += vision ? 1 : 0;
  }
  // CAN silence: poses keep flowing, flagged as propagated without odometry, and odometry comes back.
  EXPECT_GE(silent_poses, 8) << "10 Hz poses must go on while the bus is silent";
  EXPECT_EQ(silent_with_odometry, 0);
  EXPECT_GT(later_with_odometry, 30);
  // Black frames: no vision update while the camera shows nothing; updates before and after.
  EXPECT_GE(black_poses, 8);
  EXPECT_EQ(black_with_vision, 0);
  EXPECT_GT(vision_before, 0);
  EXPECT_GT(vision_after, 0) << "vision updates resume after the black frames";
  // Lost mode (EST-47): 1.5 s of black frames at 5 Hz are more than lost.after_frames (5) poor frames. Health says
  // so (fault bit 8, held for the period in which it happened), the SLAM tracks again, and the flag clears.
  EXPECT_GE(lost_health, 1) << "a health packet flags the lost spell";
  EXPECT_EQ(last_flags & telemetry::fault_flags::kVisionLost, 0u) << "cleared once it tracks again";
  EXPECT_NE(faulty.err.find("lost_events=1 recoveries=1 "), std::string::npos) << faulty.err;
  EXPECT_NE(clean.err.find("lost_events=0 recoveries=0 frames_lost=0"), std::string::npos) << clean.err;
  for (const auto& p : clean.packets) {
    if (p.apid != telemetry::Apid::kHealth) continue;
    EXPECT_EQ(p.health.fault_flags & telemetry::fault_flags::kVisionLost, 0u);
  }
  // Corrupted, duplicated and reordered frames are refused and counted, never used.
  EXPECT_GT(rejected, 10u);
  // The link went down for 0.5 s: sends failed, the ground saw the gap, and the run went on.
  EXPECT_GT(send_failures, 0u);
  EXPECT_GT(faulty.summary["sequence_gaps"].get<int>(), 0);
  EXPECT_EQ(faulty.summary["crc_errors"], 0);
  EXPECT_EQ(clean.summary["sequence_gaps"], 0);
  // Recovery. Refused frames, camera faults and the lost link cost centimetres of the 6 m drive. Through a total
  // silence of the odometry (no wheel and no gyro sample) the model coasts on the last velocity and turn rate
  // (rover_motion_model.hpp); this recording's scrolled texture is no real scene, and its vision updates pull the
  // coasting speed down: measured 0.66 m behind (0.78 m when the model did not turn and had σ 0.3 m/s/√s).
  EXPECT_LT(end_distance(clean, faulty_no_silence), 0.15)
      << "clean (" << clean.last.position[0] << ", " << clean.last.position[1] << ") faulty without silence ("
      << faulty_no_silence.last.position[0] << ", " << faulty_no_silence.last.position[1] << ")";
  EXPECT_LT(end_distance(clean, faulty), 0.75);
}

// APP-19, INT-11, faults the test above leaves out: a CAN burst, CAN timestamps jumping backward and forward, saturated
// frames, a camera timestamp gap and a jump of the flight software's own clock. The run goes on, poses keep
// flowing and stay finite, a saturated image gives no vision update, the burst's frames that arrive behind the
// fusion horizon are counted, the CAN time jumps are refused and counted by the plausibility gate (a sample stamped
// ahead of the clock, or behind its stream's newest sample), and the estimate ends near the clean run's.
TEST_F(CairnFsw, ABurstSaturatedFramesACameraGapAndAClockJumpAreSurvivedAndRecoveredFrom) {
  const fs::path c = config();
  TestRecordingOptions o;
  o.duration_s = 12.0;
  o.camera_rate_hz = 5.0;
  const fs::path r = recording(o);
  const fs::path faults = dir_ / "faults-timing.yaml";
  std::ofstream(faults) << "format: cairn-faults\nversion: 1\nseed: 12\n"
                           "can:\n  burst: [2, 0.4]\n  time_jumps: [3, 0.3, -0.2, 4.5, 0.3, 0.15]\n"
                           "camera:\n  saturated: [6, 1.2]\n  time_jumps: [8.5, 0.6, 0.4]\n"
                           "clock:\n  jumps: [10, 0.2, 0.3]\n";
  // The same plan with a CAN silence of each time jump's window instead: what losing that odometry costs.
  const fs::path silence = dir_ / "faults-silence.yaml";
  {
    std::string text = read_text(faults);
    const std::string jumps = "  time_jumps: [3, 0.3, -0.2, 4.5, 0.3, 0.15]\n";
    text.replace(text.find(jumps), jumps.size(), "  silence: [3, 0.3, 4.5, 0.3]\n");
    std::ofstream(silence) << text;
  }
  const FlightRun clean = fly("timing-clean", c, r);
  const FlightRun faulty = fly("timing-faulty", c, r, faults);
  const FlightRun silent = fly("timing-silence", c, r, silence);
  ASSERT_FALSE(HasFailure());
  const auto rel = [](Timestamp t) { return t.seconds_f() - 1.0; };  // the test recording starts at 1 s
  int saturated_poses = 0, saturated_with_vision = 0, vision_after = 0, can_jump_poses = 0;
  for (const auto& p : faulty.packets) {
    if (p.apid != telemetry::Apid::kPose) continue;
    const double t = rel(p.pose.time);
    const bool vision = (p.pose.flags & telemetry::pose_flags::kVisionUpdated) != 0;
    if (t > 6.3 && t < 7.1) {
      ++saturated_poses;
      saturated_with_vision += vision ? 1 : 0;
    }
    if (t > 7.6) vision_after += vision ? 1 : 0;
    if ((t > 3.0 && t < 3.4) || (t > 4.5 && t < 4.9)) ++can_jump_poses;
  }
  std::uint32_t rejected[2] = {0, 0};
  for (const FlightRun* run : {&clean, &faulty}) {
    for (const auto& p : run->packets) {
      if (p.apid != telemetry::Apid::kHealth) continue;
      rejected[run == &faulty ? 1 : 0] = p.health.rejected_inputs;
      EXPECT_EQ(p.health.heap_allocs_after_init, 0u);
    }
  }
  EXPECT_GE(faulty.poses, 100) << "10 Hz poses for 12 s";
  EXPECT_GE(can_jump_poses, 6) << "poses go on while the CAN timestamps jump";
  EXPECT_GE(saturated_poses, 6);
  EXPECT_EQ(saturated_with_vision, 0) << "a saturated image has no features to update with";
  EXPECT_GT(vision_after, 0) << "vision updates resume after the saturated frames";
  EXPECT_GT(rejected[1], rejected[0]) << "frames held behind the fusion horizon and jumped times are counted";
  // The CAN time jumps: 0.3 s of 100 Hz wheels and 200 Hz gyro each. Forward by 0.15 s, every sample of the
  // window is stamped ahead of the clock; backward by 0.2 s, those of its first 0.2 s are behind their stream's
  // newest sample (the last 0.1 s overtakes it again, behind the fusion horizon: the tracker drops them as late).
  // None is counted as a wheel value fault.
  const std::regex gate_line(R"(wheel_out_of_range=(\d+) wheel_rebased=(\d+) time_ahead=(\d+) time_behind=(\d+)\))");
  std::smatch m;
  ASSERT_TRUE(std::regex_search(faulty.err, m, gate_line)) << faulty.err;
  EXPECT_EQ(m[1], "0");
  EXPECT_EQ(m[2], "0");
  EXPECT_GE(std::stoi(m[3]), 87) << "90 wheel and gyro samples in the forward window";
  EXPECT_LE(std::stoi(m[3]), 91);
  EXPECT_GE(std::stoi(m[4]), 57) << "60 samples of the backward window's first 0.2 s";
  EXPECT_LE(std::stoi(m[4]), 61);
  EXPECT_NE(clean.err.find("time_ahead=0 time_behind=0)"), std::string::npos) << clean.err;
  EXPECT_NE(faulty.err.find("integrity: divergences=0 resets=0 "), std::string::npos) << faulty.err;
  // Recovery. A refused window costs its odometry, as a CAN silence of it does. Measured on this drive with the
  // other faults of this plan, over 8 placements (0.3-s jumps of -0.2 and +0.15 s at (3, 4.5), (4, 5), (7, 9.2),
  // (1.5, 3.5) s and alone at 3 and 4.5 s; 0.5-s jumps of -0.05 and +0.4 s; 0.3/0.2-s jumps of -0.03 and +0.08 s):
  // never a divergence, and each end within 0.053 m of a silence of the same windows' (0.04-0.25 m from the clean
  // run; 2.0 m at 1.5 s, still in the start-up, where this recording's scrolled texture pulls the coasting speed
  // down for silences alike: see the test above). Before the gate checked times: 0.04-0.35 m (2.4 m at 1.5 s), a
  // speed divergence and a reset in 5 of the 8. Since a frame that does not track counts no misses (the saturated
  // frames keep the map), this placement ends 0.159 m from the clean run and its silence 0.093 m (0.093 and 0.115
  // before): the two swap within the spread above, so the bound is that spread's, and the comparison with the
  // silence below is the test of the gate.
  const double d = end_distance(clean, faulty);
  const double d_silence = end_distance(clean, silent);
  EXPECT_LT(d, 0.25) << "clean (" << clean.last.position[0] << ", " << clean.last.position[1] << ") faulty ("
                     << faulty.last.position[0] << ", " << faulty.last.position[1] << ")";
  EXPECT_LT(d, d_silence + 0.08) << "a time jump costs what a silence of its window costs (" << d_silence << " m)";
  std::printf("timing faults: %d poses, rejected inputs %u (clean %u), end %.3f m from the clean run (a silence of "
              "the CAN jump windows instead: %.3f m)\n",
              faulty.poses, rejected[1], rejected[0], d, d_silence);
}

// APP-21: "camera frame dropped" (7) and "UDP send failing" (8) are events, rate-limited: one when the episode
// begins, at most one a second while it lasts, one when it ends with the episode's total.
TEST_F(CairnFsw, CameraDropsAndAFailingLinkAreReportedAsRateLimitedEvents) {
  const fs::path c = config();
  TestRecordingOptions o;
  o.duration_s = 12.0;
  o.camera_rate_hz = 5.0;
  const fs::path r = recording(o);
  const fs::path faults = dir_ / "faults.yaml";
  // Drops in [1, 5) s, the link down in [7, 9) s: the drop events all reach the ground.
  std::ofstream(faults) << "format: cairn-faults\nversion: 1\nseed: 5\n"
                           "camera:\n  dropped: [1, 4]\n"
                           "link:\n  down: [7, 2]\n";
  const FlightRun run = fly("events", c, r, faults);
  ASSERT_FALSE(run.packets.empty()) << run.err;
  std::uint32_t drops = 0, failures = 0;
  std::int64_t drop_events = 0, drop_count = 0, drop_ended_total = -1, udp_ended = 0, udp_total = -1;
  for (const auto& p : run.packets) {
    if (p.apid == telemetry::Apid::kHealth) {
      drops = p.health.camera_drops;
      failures = p.health.udp_send_failures;
    }
    if (p.apid != telemetry::Apid::kEvents) continue;
    if (p.event.id == telemetry::EventId::kCameraFrameDropped) {
      ++drop_events;
      ASSERT_EQ(p.event.arg_count, 4);
      drop_count += p.event.args[0];
      if (p.event.args[2] == 2) drop_ended_total = p.event.args[3];
      const double t = p.event.time.seconds_f() - 1.0;
      EXPECT_GT(t, 0.9);
      EXPECT_LT(t, 6.3) << "the episode ends one quiet second after the last drop";
    }
    if (p.event.id == telemetry::EventId::kUdpSendFailing) {
      EXPECT_EQ(p.event.args[2], 2) << "while the link is down the episode's own events are lost";
      ++udp_ended;
      udp_total = p.event.args[1];
      EXPECT_EQ(p.event.args[0], static_cast<std::int64_t>(Status::kIoError));
    }
  }
  // 4 s without frames at 5 Hz: 20 drops, reported in 2..7 events (began, one a second, ended) that add up.
  EXPECT_EQ(drops, 20u);
  EXPECT_EQ(drop_count, 20);
  EXPECT_EQ(drop_ended_total, 20);
  EXPECT_GE(drop_events, 2);
  EXPECT_LE(drop_events, 7);
  // 2 s down: every send failed (about 2 s x (50 Hz poses/5 + ...) packets); one event after it, with the total.
  EXPECT_GT(failures, 20u);
  EXPECT_EQ(udp_ended, 1);
  EXPECT_EQ(udp_total, static_cast<std::int64_t>(failures));
}

// APP-22: NaN, infinity and huge values put into DECODED wheel and gyro values are refused by the plausibility
// gate, counted (health, summary), reported (event 10), and never reach the state: the run ends where the clean
// run ends.
TEST_F(CairnFsw, NanInfAndHugeDecodedValuesAreRefusedCountedAndNeverReachTheState) {
  const fs::path c = config();
  TestRecordingOptions o;
  o.duration_s = 8.0;
  o.camera_rate_hz = 5.0;
  const fs::path r = recording(o);
  const fs::path faults = dir_ / "faults.yaml";
  std::ofstream(faults) << "format: cairn-faults\nversion: 1\nseed: 9\n"
                           "decoded:\n  gyro_nan: 0.05\n  gyro_inf: 0.02\n  gyro_huge: 0.02\n  wheel_huge: 0.03\n"
                           "  windows: [1, 5]\n";
  const FlightRun clean = fly("clean", c, r);
  const FlightRun decoded = fly("decoded", c, r, faults);
  ASSERT_FALSE(HasFailure());
  std::smatch m;
  const std::regex gate_line(
      R"(inputs_refused=(\d+) \(gyro_non_finite=(\d+) gyro_out_of_range=(\d+) wheel_out_of_range=(\d+) )"
      R"(wheel_rebased=(\d+) time_ahead=(\d+) time_behind=(\d+)\) decoded_faults_injected=(\d+))");
  ASSERT_TRUE(std::regex_search(decoded.err, m, gate_line)) << decoded.err;
  const int refused = std::stoi(m[1]), injected = std::stoi(m[8]);
  // ~5 s of 200 Hz gyro at 9 % and 100 Hz wheels at 3 %: about 90 + 15 faults, every one refused.
  EXPECT_GT(injected, 60);
  EXPECT_EQ(refused, injected);
  EXPECT_GT(std::stoi(m[2]), 0);
  EXPECT_GT(std::stoi(m[3]), 0);
  EXPECT_GT(std::stoi(m[4]), 0);
  EXPECT_EQ(m[5], "0");
  EXPECT_EQ(m[6], "0") << "decoded values carry their true times";
  EXPECT_EQ(m[7], "0");
  EXPECT_NE(clean.err.find("inputs_refused=0 "), std::string::npos) << clean.err;
  std::uint32_t rejected = 0;
  std::int64_t gyro_events = 0, wheel_events = 0, event_count = 0;
  for (const auto& p : decoded.packets) {
    if (p.apid == telemetry::Apid::kHealth) rejected = p.health.rejected_inputs;
    if (p.apid == telemetry::Apid::kEvents && p.event.id == telemetry::EventId::kMeasurementRejected) {
      (p.event.args[0] == 1 ? gyro_events : wheel_events) += 1;
      event_count += p.event.args[3] * (p.event.args[2] == 2 ? 1 : 0);  // the totals of the ended episodes
    }
  }
  EXPECT_GE(rejected, static_cast<std::uint32_t>(refused));
  // Rate-limited: began, about one a second for 5 s, ended, per source.
  EXPECT_GE(gyro_events, 2);
  EXPECT_LE(gyro_events, 8);
  EXPECT_GE(wheel_events, 2);
  EXPECT_LE(wheel_events, 8);
  EXPECT_GT(event_count, 0);
  EXPECT_LE(event_count, refused);
  // Nothing of it reached the state: the estimate ends where the clean one does (a refused gyro sample only
  // shortens the interval the next one covers).
  EXPECT_LT(end_distance(clean, decoded), 0.05)
      << "clean (" << clean.last.position[0] << ", " << clean.last.position[1] << ") decoded faults ("
      << decoded.last.position[0] << ", " << decoded.last.position[1] << ")";
}

// APP-24: valgrind's memcheck finds no error (invalid read or write, uninitialised value used in a branch,
// definite leak) in a short replay. Skips, saying so, where valgrind is not installed or cairn-fsw carries the
// sanitizers (ASan's shadow memory and valgrind exclude each other).
TEST_F(CairnFsw, ValgrindMemcheckIsCleanOnAShortReplay) {
#if CAIRN_FSW_SANITIZED
  GTEST_SKIP() << "cairn-fsw is built with the sanitizers: valgrind cannot run it (the host build runs this test)";
#endif
  std::string valgrind;
  if (const char* path = std::getenv("PATH")) {
    std::istringstream dirs(path);
    for (std::string d; std::getline(dirs, d, ':');) {
      if (!d.empty() && access((fs::path(d) / "valgrind").c_str(), X_OK) == 0) {
        valgrind = (fs::path(d) / "valgrind").string();
        break;
      }
    }
  }
  if (valgrind.empty()) GTEST_SKIP() << "valgrind is not installed (toolchain/run setup installs it): memcheck not run";
  const fs::path c = config();
  TestRecordingOptions o;
  o.duration_s = 2.0;
  o.camera_rate_hz = 2.5;
  const fs::path r = recording(o);
  std::vector<std::string> argv{valgrind, "--tool=memcheck", "--error-exitcode=97", "--leak-check=full",
                                "--errors-for-leak-kinds=definite", "--track-origins=no", CAIRN_FSW_EXE, "--config",
                                c.string(), "--replay", r.string(), "--telemetry", "127.0.0.1:9"};
  Subprocess run(argv, (dir_ / "valgrind_stdout.txt").string());
  ASSERT_TRUE(run.ok());
  const int code = run.wait(kWaitMs);
  const std::string err = run.stderr_text();
  EXPECT_EQ(code, 0) << err;
  EXPECT_NE(err.find("ERROR SUMMARY: 0 errors"), std::string::npos) << err;
  EXPECT_NE(err.find("cairn-fsw: done:"), std::string::npos) << err;
}

TEST_F(CairnFsw, ABadFaultPlanStopsTheStartWithItsLine) {
  const fs::path c = config();
  const fs::path r = recording();
  const fs::path faults = dir_ / "faults.yaml";
  std::ofstream(faults) << "format: cairn-faults\nversion: 1\ncan:\n  silence: [3]\n";
  std::string err;
  EXPECT_EQ(run_fsw({"--config", c.string(), "--replay", r.string(), "--telemetry", "127.0.0.1:9", "--faults",
                     faults.string()},
                    err),
            1);
  EXPECT_NE(err.find("faults.yaml:4"), std::string::npos) << err;
  EXPECT_NE(err.find("pairs"), std::string::npos) << err;
}

}  // namespace
}  // namespace cairn::test

namespace cairn::test {
namespace {

// Nothing vanishes uncounted: a recording with corrupted CAN lines, a truncated PGM and a PGM of random bytes is
// replayed to the end; every corruption is counted by its reason in health, in cairn-ground's summary and in
// the exit line, stderr says so once per kind with where the first one was, and the run equals the clean one up
// to the first corrupted input, with as many poses.
TEST_F(CairnFsw, EveryCorruptedInputIsCountedByReasonAndTheRestOfTheRunIsTheCleanOne) {
  const fs::path c = config();
  TestRecordingOptions o;
  o.duration_s = 8.0;
  o.camera_rate_hz = 10.0;
  const fs::path clean_rec = recording(o);
  const fs::path bad_rec = dir_ / "corrupted";
  fs::copy(clean_rec, bad_rec, fs::copy_options::recursive);
  // 50 CAN lines from 4 s on, every 7th (so that no two frames of one message in a row are lost: the rolling
  // counter's gap stays one the validator accepts), become lines no candump parser reads.
  const double first_corruption_s = 4.0;
  constexpr int kCorruptLines = 50;
  {
    std::ifstream in(bad_rec / "can.log");
    std::vector<std::string> lines;
    for (std::string l; std::getline(in, l);) lines.push_back(l);
    std::size_t first = 0;
    while (first < lines.size() && std::stod(lines[first].substr(1, 17)) < 1.0 + first_corruption_s) ++first;
    ASSERT_LT(first + 7 * kCorruptLines, lines.size());
    for (int k = 0; k < kCorruptLines; ++k) lines[first + 7 * static_cast<std::size_t>(k)] = "corrupted #" + std::to_string(k);
    std::ofstream out(bad_rec / "can.log");
    for (const auto& l : lines) out << l << "\n";
  }
  // Frames 45 (t = 4.5 s) and 50: one truncated to 100 bytes, one replaced by random bytes of the same size.
  const fs::path truncated = bad_rec / "camera0" / "000045.pgm";
  const fs::path random = bad_rec / "camera0" / "000050.pgm";
  ASSERT_TRUE(fs::exists(truncated) && fs::exists(random));
  fs::resize_file(truncated, 100);
  {
    const auto size = fs::file_size(random);
    std::ofstream out(random, std::ios::binary | std::ios::trunc);
    unsigned s = 12345;
    for (std::uintmax_t i = 0; i < size; ++i) {
      s = s * 1103515245U + 12345U;
      out.put(static_cast<char>((s >> 16) & 0xFF));
    }
  }

  const FlightRun clean = fly("clean", c, clean_rec);
  const FlightRun bad = fly("corrupted", c, bad_rec);
  // Health: the last packet's counts by reason, nothing in the clean run.
  const auto last_health = [](const FlightRun& run) {
    telemetry::HealthTelemetry h{};
    for (const auto& p : run.packets) {
      if (p.apid == telemetry::Apid::kHealth) h = p.health;
    }
    return h;
  };
  const telemetry::HealthTelemetry hc = last_health(clean), hb = last_health(bad);
  EXPECT_EQ(hc.rejected_inputs, 0u);
  EXPECT_EQ(hc.camera_bad_frames + hc.can_malformed + hc.can_refused + hc.can_time_jumps, 0u);
  EXPECT_EQ(hb.camera_bad_frames, 2u) << "a truncated and a random-bytes PGM";
  EXPECT_EQ(hb.camera_drops, 0u) << "nothing was dropped: the two frames were bad, and are counted as such";
  EXPECT_EQ(hb.can_malformed, static_cast<std::uint32_t>(kCorruptLines));
  EXPECT_EQ(hb.can_wrong_length + hb.can_refused + hb.can_time_jumps + hb.can_unknown_id, 0u);
  EXPECT_EQ(hb.rejected_inputs, static_cast<std::uint32_t>(kCorruptLines + 2));
  // cairn-ground's summary and cairn-fsw's exit line say the same.
  EXPECT_EQ(bad.summary["camera_bad_frames"], 2) << bad.summary.dump();
  EXPECT_EQ(bad.summary["camera_drops"], 0);
  EXPECT_EQ(bad.summary["can_rejected"], kCorruptLines);
  EXPECT_EQ(bad.summary["rejected_inputs"], kCorruptLines + 2);
  EXPECT_EQ(clean.summary["can_rejected"], 0);
  EXPECT_NE(bad.err.find("camera_drops=0 camera_bad_frames=2 can_rejected=50 rejected_inputs=52"), std::string::npos)
      << bad.err;
  EXPECT_NE(clean.err.find("camera_drops=0 camera_bad_frames=0 can_rejected=0 rejected_inputs=0"), std::string::npos)
      << clean.err;
  // In words, once per kind, with the first place.
  const auto count = [](const std::string& text, const std::string& what) {
    std::size_t n = 0;
    for (std::size_t at = text.find(what); at != std::string::npos; at = text.find(what, at + 1)) ++n;
    return n;
  };
  EXPECT_EQ(count(bad.err, "cairn-fsw: warning: 2 camera frames could not be read"), 1u) << bad.err;
  EXPECT_NE(bad.err.find("000045.pgm"), std::string::npos) << bad.err;
  EXPECT_EQ(count(bad.err, "cairn-fsw: warning: 50 CAN frames were malformed"), 1u) << bad.err;
  EXPECT_NE(bad.err.find("can.log:"), std::string::npos) << bad.err;
  EXPECT_EQ(clean.err.find("cairn-fsw: warning:"), std::string::npos) << clean.err;
  // The rest is the clean run: as many poses, and the same ones up to the first corrupted input.
  EXPECT_EQ(bad.poses, clean.poses);
  std::vector<const telemetry::PoseTelemetry*> pc, pb;
  for (const auto& p : clean.packets) if (p.apid == telemetry::Apid::kPose) pc.push_back(&p.pose);
  for (const auto& p : bad.packets) if (p.apid == telemetry::Apid::kPose) pb.push_back(&p.pose);
  std::size_t compared = 0;
  for (std::size_t i = 0; i < std::min(pc.size(), pb.size()); ++i) {
    if (pc[i]->time.seconds_f() - 1.0 >= first_corruption_s - 0.1) break;  // the fusion horizon holds poses back
    ASSERT_EQ(pc[i]->time.ns, pb[i]->time.ns) << i;
    for (int k = 0; k < 3; ++k) ASSERT_EQ(pc[i]->position[static_cast<std::size_t>(k)], pb[i]->position[static_cast<std::size_t>(k)]) << i;
    for (int k = 0; k < 4; ++k) ASSERT_EQ(pc[i]->quaternion[static_cast<std::size_t>(k)], pb[i]->quaternion[static_cast<std::size_t>(k)]) << i;
    ++compared;
  }
  EXPECT_GT(compared, 30u) << "poses up to the first corrupted input";
  std::printf("corrupted run: %zu poses compared equal before the first corruption; stderr:\n%s", compared, bad.err.c_str());
}

}  // namespace
}  // namespace cairn::test
