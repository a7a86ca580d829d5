#pragma once
// cairn-slam's camera mode (tools/slam/README.md): RoverSlam and the vision front end over a recording with
// camera0/. args are the command line after the program name; the recording is the first positional argument or
// --recording DIR. Exit code: 0 ok, 1 bad input (the message names the file and line), 2 usage.
#include <ostream>
#include <string>
#include <vector>

namespace cairn::slam_cli {

int visual_command(const char* prog, const std::vector<std::string>& args);
int visual_usage(std::ostream& out);

}  // namespace cairn::slam_cli
