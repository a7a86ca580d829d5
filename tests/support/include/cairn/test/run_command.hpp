#pragma once
// Running a tool from a test or a benchmark, and reading the one-line JSON object cairn's tools print.
#include <string>
#include <string_view>

namespace cairn::test {

struct CommandResult {
  int exit_code = -1;  // the exit status; -1 when the command could not start or did not exit normally
  std::string output;  // its standard output (add " 2>&1" to the command for standard error too)
};

// Runs `command` through the shell (popen) and waits for it.
[[nodiscard]] CommandResult run_command(const std::string& command);

// The number after "key": in a flat JSON object; true and false read as 1 and 0; NaN when the key is absent.
[[nodiscard]] double json_number(std::string_view json, std::string_view key);

}  // namespace cairn::test
