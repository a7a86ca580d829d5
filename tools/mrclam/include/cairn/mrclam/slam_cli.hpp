#pragma once
// The `slam` command line, shared by `cairn-mrclam slam` and `cairn-slam` (so both run the same code):
//   PROG RECORDING_DIR [--tum OUT] [--map OUT] [--timing OUT] [--json] [--set KEY=VALUE]...
// Runs run_slam2d() (slam2d.hpp) with mrclam_slam_options() or victoria_slam_options() (by recording.yaml's
// source.dataset) and the --set overrides; prints the counts and ATE (or one JSON object with --json); writes the
// estimate (TUM), the map and the per-scan timing when asked. Exit code: 0 ok, 1 faults or prediction failures
// or an unwritable output, 2 usage. Throws std::runtime_error from run_slam2d on a bad recording.
#include <string>
#include <vector>

namespace cairn::mrclam {

int slam_command(const char* prog, const std::vector<std::string>& args);
int slam_usage(const char* prog);

}  // namespace cairn::mrclam
