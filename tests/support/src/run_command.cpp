#include "cairn/test/run_command.hpp"

#include <sys/wait.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>

namespace cairn::test {

CommandResult run_command(const std::string& command) {
  CommandResult r;
  std::FILE* pipe = ::popen(command.c_str(), "r");
  if (pipe == nullptr) return r;
  std::array<char, 4096> chunk{};
  std::size_t n = 0;
  while ((n = std::fread(chunk.data(), 1, chunk.size(), pipe)) > 0) r.output.append(chunk.data(), n);
  const int status = ::pclose(pipe);
  r.exit_code = status != -1 && WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

double json_number(std::string_view json, std::string_view key) {
  std::string needle;
  needle.reserve(key.size() + 3);
  needle.append("\"").append(key).append("\":");
  const std::size_t at = json.find(needle);
  if (at == std::string_view::npos) return std::nan("");
  std::size_t i = at + needle.size();
  while (i < json.size() && json[i] == ' ') ++i;
  const std::string_view rest = json.substr(i);
  if (rest.starts_with("true")) return 1.0;
  if (rest.starts_with("false")) return 0.0;
  const std::string number(rest.substr(0, rest.find_first_of(",}] \n")));
  char* end = nullptr;
  const double v = std::strtod(number.c_str(), &end);
  return end != nullptr && end != number.c_str() ? v : std::nan("");
}

}  // namespace cairn::test
