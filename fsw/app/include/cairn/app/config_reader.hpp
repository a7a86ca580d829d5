#pragma once
// Reading configuration at start: every value is checked against what is expected, every error names the file
// and line, and keys nobody asked for are errors too (a misspelt key must not silently fall back to a default).
// Init-time only: it allocates and uses yaml-cpp, which the runtime paths never do.
//
// Usage: read every field through a ConfigNode, call finish() on each mapping when done, then look at
// ConfigFile::ok(). After the first error, readers return their defaults and record nothing more, so one run
// reports the first problem precisely instead of a cascade.
#include <cstdint>
#include <initializer_list>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

namespace YAML {
class Node;
}

namespace cairn::app {

class ConfigFile;

class ConfigNode {
 public:
  ConfigNode(ConfigFile* file, std::shared_ptr<const YAML::Node> node, std::string path);

  [[nodiscard]] bool has(std::string_view key) const;
  [[nodiscard]] bool is_map() const;
  // A required mapping; an empty node after an error.
  [[nodiscard]] ConfigNode section(std::string_view key);
  // An optional mapping: absent is fine (returns an empty node whose readers give their defaults).
  [[nodiscard]] ConfigNode optional_section(std::string_view key);
  // The elements of a required sequence of mappings.
  [[nodiscard]] std::vector<ConfigNode> sequence(std::string_view key);

  [[nodiscard]] double number(std::string_view key, double min, double max);
  [[nodiscard]] double number_or(std::string_view key, double fallback, double min, double max);
  [[nodiscard]] std::int64_t integer(std::string_view key, std::int64_t min, std::int64_t max);
  [[nodiscard]] std::int64_t integer_or(std::string_view key, std::int64_t fallback, std::int64_t min, std::int64_t max);
  [[nodiscard]] bool boolean(std::string_view key);
  [[nodiscard]] bool boolean_or(std::string_view key, bool fallback);
  [[nodiscard]] std::string text(std::string_view key);
  [[nodiscard]] std::string text_or(std::string_view key, std::string_view fallback);
  // One of `choices`; returns its index (0 after an error).
  [[nodiscard]] int choice(std::string_view key, std::initializer_list<std::string_view> choices);
  [[nodiscard]] int choice_or(std::string_view key, int fallback, std::initializer_list<std::string_view> choices);
  // A sequence of exactly `count` numbers (count < 0: any length), each within [min, max].
  [[nodiscard]] std::vector<double> numbers(std::string_view key, int count, double min, double max);
  // An optional sequence of non-empty names (absent: empty).
  [[nodiscard]] std::vector<std::string> texts_or_empty(std::string_view key);
  // A path relative to the configuration file's folder, unless absolute.
  [[nodiscard]] std::string path(std::string_view key);
  [[nodiscard]] std::string path_or(std::string_view key, std::string_view fallback);

  // Reports the first key of this mapping that no reader asked for.
  void finish();

  // Records an error at this node (or at `key` within it).
  void error(std::string_view key, const std::string& message);

 private:
  [[nodiscard]] bool fetch(std::string_view key, YAML::Node& out, bool required);
  [[nodiscard]] std::string where(std::string_view key) const;

  ConfigFile* file_;
  std::shared_ptr<const YAML::Node> node_;
  std::string path_;
  std::vector<std::string> used_;
};

class ConfigFile {
 public:
  // Loads and parses `filename`; on failure ok() is false and error() says why, with the line.
  explicit ConfigFile(std::string filename);
  // Parses `text` as if it came from `filename` (for tests).
  static ConfigFile from_string(std::string_view text, std::string filename);

  [[nodiscard]] ConfigNode root();
  [[nodiscard]] bool ok() const noexcept { return error_.empty(); }
  // "file:line: path.to.key: what is wrong (expected ...)".
  [[nodiscard]] const std::string& error() const noexcept { return error_; }
  [[nodiscard]] const std::string& filename() const noexcept { return filename_; }
  [[nodiscard]] std::string directory() const;

  void record(int line, const std::string& message);

 private:
  ConfigFile() = default;
  std::string filename_;
  std::shared_ptr<YAML::Node> root_;
  std::string error_;
};

}  // namespace cairn::app
