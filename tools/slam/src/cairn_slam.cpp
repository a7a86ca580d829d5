// cairn-slam --recording DIR --out TRAJ.tum [options]: SLAM over a recording, in the mode its contents call for.
//   - range-bearing: recording.yaml names a detections file that exists (MRCLAM, Victoria Park): tools/mrclam's
//     run_slam2d through the executive (slam_cli.hpp; the same code as `cairn-mrclam slam`);
//   - camera: anything else, normally a recording with camera0/: fsw/slam's FusionLoop over RoverSlam and the
//     vision front end (visual_slam.hpp), which reports precisely what is missing from a folder that is not a
//     camera recording.
// The recording is --recording DIR anywhere, or the first argument; --out (alias --tum) names the trajectory in
// both modes; --help with a recording lists that mode's flags; an unknown flag is an error in both.
#include <exception>
#include <filesystem>
#include <iostream>
#include <string>
#include <vector>

#include <yaml-cpp/yaml.h>

#include "cairn/mrclam/slam_cli.hpp"
#include "cairn/slam_cli/visual_slam.hpp"

namespace {

namespace fs = std::filesystem;

bool has_detections(const fs::path& rec) {
  const fs::path yaml = rec / "recording.yaml";
  if (!fs::exists(yaml)) return false;
  fs::path detections = rec / "detections.csv";
  try {
    const YAML::Node root = YAML::LoadFile(yaml.string());
    if (root["detections"] && root["detections"]["file"]) {
      detections = rec / root["detections"]["file"].as<std::string>();
    }
  } catch (const YAML::Exception&) {
    // Either mode reports the parse error with its line; the default file name decides the mode meanwhile.
  }
  return fs::exists(detections);
}

int usage(int code) {
  std::cerr << "cairn-slam: SLAM over a recording, in the mode its contents call for; with --recording DIR,\n"
               "--help lists that mode's flags only.\n\n";
  std::cerr << "range-bearing mode (recording.yaml with a detections file: MRCLAM, Victoria Park):\n";
  cairn::mrclam::slam_usage("cairn-slam");
  cairn::slam_cli::visual_usage(std::cerr);
  return code;
}

}  // namespace

int main(int argc, char** argv) {
  const char* prog = "cairn-slam";
  std::vector<std::string> args(argv + 1, argv + argc);
  if (args.empty()) return usage(2);
  // Normalise to the positional form: RECORDING_DIR first.
  bool have_recording = !args[0].starts_with("-");
  for (std::size_t i = 0; i + 1 < args.size(); ++i) {
    if (args[i] == "--recording") {
      const std::string rec = args[i + 1];
      args.erase(args.begin() + static_cast<std::ptrdiff_t>(i), args.begin() + static_cast<std::ptrdiff_t>(i) + 2);
      args.insert(args.begin(), rec);
      have_recording = true;
      break;
    }
  }
  if (!have_recording) {
    for (const std::string& a : args) {
      if (a == "-h" || a == "--help") return usage(0);
    }
    std::cerr << prog << ": a recording is required (--recording DIR)\n";
    return usage(2);
  }
  try {
    if (has_detections(args[0])) return cairn::mrclam::slam_command(prog, args);
    // The camera mode runs the EKF (fsw/slam); the peers of `--estimator` are range-bearing estimators.
    for (std::size_t i = 1; i < args.size(); ++i) {
      if (args[i] != "--estimator") continue;
      if (i + 1 < args.size() && args[i + 1] == "ekf") {
        args.erase(args.begin() + static_cast<std::ptrdiff_t>(i), args.begin() + static_cast<std::ptrdiff_t>(i) + 2);
        break;
      }
      std::cerr << prog << ": --estimator " << (i + 1 < args.size() ? args[i + 1] : std::string("(none)"))
                << ": a camera recording runs the EKF only (fastslam2, rbpf and me take range-bearing recordings: "
                   "docs/estimators.md)\n";
      return 2;
    }
    return cairn::slam_cli::visual_command(prog, args);
  } catch (const std::exception& e) {
    std::cerr << prog << ": " << e.what() << "\n";
    return 1;
  }
}
