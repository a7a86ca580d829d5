#include "cairn/app/config_reader.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <sstream>

#include <yaml-cpp/yaml.h>

namespace cairn::app {
namespace {

int line_of(const YAML::Node& node) {
  const YAML::Mark mark = node.Mark();
  return mark.line < 0 ? 0 : mark.line + 1;  // yaml-cpp counts lines from 0
}

std::string quoted(const YAML::Node& node) {
  if (node.IsScalar()) return "'" + node.Scalar() + "'";
  if (node.IsSequence()) return "a sequence";
  if (node.IsMap()) return "a mapping";
  return "nothing";
}

std::string format_number(double v) {
  std::ostringstream s;
  s << v;
  return s.str();
}

}  // namespace

// ---- ConfigFile -------------------------------------------------------------------------------------------

ConfigFile::ConfigFile(std::string filename) : filename_(std::move(filename)) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(filename_, ec)) {
    error_ = filename_ + ": cannot read the configuration file (no such file)";
    return;
  }
  try {
    root_ = std::make_shared<YAML::Node>(YAML::LoadFile(filename_));
  } catch (const YAML::Exception& e) {
    record(e.mark.line < 0 ? 0 : e.mark.line + 1, "YAML syntax error: " + e.msg);
  }
}

ConfigFile ConfigFile::from_string(std::string_view text, std::string filename) {
  ConfigFile f;
  f.filename_ = std::move(filename);
  try {
    f.root_ = std::make_shared<YAML::Node>(YAML::Load(std::string(text)));
  } catch (const YAML::Exception& e) {
    f.record(e.mark.line < 0 ? 0 : e.mark.line + 1, "YAML syntax error: " + e.msg);
  }
  return f;
}

ConfigNode ConfigFile::root() {
  auto node = root_ ? std::shared_ptr<const YAML::Node>(root_) : std::make_shared<const YAML::Node>();
  ConfigNode n(this, node, "");
  if (ok() && !node->IsMap()) record(0, "the configuration must be a YAML mapping");
  return n;
}

std::string ConfigFile::directory() const {
  return std::filesystem::path(filename_).parent_path().string();
}

void ConfigFile::record(int line, const std::string& message) {
  if (!error_.empty()) return;
  error_ = filename_ + ":" + std::to_string(line) + ": " + message;
}

// ---- ConfigNode -------------------------------------------------------------------------------------------

ConfigNode::ConfigNode(ConfigFile* file, std::shared_ptr<const YAML::Node> node, std::string path)
    : file_(file), node_(std::move(node)), path_(std::move(path)) {}

std::string ConfigNode::where(std::string_view key) const {
  if (path_.empty()) return std::string(key);
  if (key.empty()) return path_;
  return path_ + "." + std::string(key);
}

void ConfigNode::error(std::string_view key, const std::string& message) {
  int line = line_of(*node_);
  if (!key.empty() && node_->IsMap()) {
    const YAML::Node child = (*node_)[std::string(key)];
    if (child.IsDefined()) line = line_of(child);
  }
  file_->record(line, where(key) + ": " + message);
}

bool ConfigNode::has(std::string_view key) const {
  return node_->IsMap() && (*node_)[std::string(key)].IsDefined();
}

bool ConfigNode::is_map() const { return node_->IsMap(); }

bool ConfigNode::fetch(std::string_view key, YAML::Node& out, bool required) {
  used_.emplace_back(key);
  if (!file_->ok()) return false;
  if (!node_->IsMap()) return false;
  // A missing key yields an invalid node that yaml-cpp refuses to rebind, so look before binding `out`.
  const YAML::Node child = (*node_)[std::string(key)];
  if (!child.IsDefined() || child.IsNull()) {
    if (required) error("", "missing key '" + std::string(key) + "'");
    return false;
  }
  out.reset(child);
  return true;
}

ConfigNode ConfigNode::section(std::string_view key) {
  YAML::Node child;
  if (!fetch(key, child, true)) return {file_, std::make_shared<const YAML::Node>(), where(key)};
  if (!child.IsMap()) error(key, "expected a mapping, got " + quoted(child));
  return {file_, std::make_shared<const YAML::Node>(child), where(key)};
}

ConfigNode ConfigNode::optional_section(std::string_view key) {
  YAML::Node child;
  if (!fetch(key, child, false)) return {file_, std::make_shared<const YAML::Node>(), where(key)};
  if (!child.IsMap()) error(key, "expected a mapping, got " + quoted(child));
  return {file_, std::make_shared<const YAML::Node>(child), where(key)};
}

std::vector<ConfigNode> ConfigNode::sequence(std::string_view key) {
  std::vector<ConfigNode> out;
  YAML::Node child;
  if (!fetch(key, child, true)) return out;
  if (!child.IsSequence()) {
    error(key, "expected a sequence, got " + quoted(child));
    return out;
  }
  for (std::size_t i = 0; i < child.size(); ++i) {
    const YAML::Node element = child[i];
    const std::string element_path = where(key) + "[" + std::to_string(i) + "]";
    if (!element.IsMap()) {
      file_->record(line_of(element), element_path + ": expected a mapping, got " + quoted(element));
      return out;
    }
    out.emplace_back(file_, std::make_shared<const YAML::Node>(element), element_path);
  }
  return out;
}

double ConfigNode::number(std::string_view key, double min, double max) {
  YAML::Node v;
  if (!fetch(key, v, true)) return min;
  double value = 0.0;
  if (!v.IsScalar() || !YAML::convert<double>::decode(v, value) || !std::isfinite(value)) {
    error(key, "expected a number in [" + format_number(min) + ", " + format_number(max) + "], got " + quoted(v));
    return min;
  }
  if (value < min || value > max) {
    error(key, "expected a number in [" + format_number(min) + ", " + format_number(max) + "], got " +
                   format_number(value));
    return min;
  }
  return value;
}

double ConfigNode::number_or(std::string_view key, double fallback, double min, double max) {
  if (!has(key)) {
    used_.emplace_back(key);
    return fallback;
  }
  return number(key, min, max);
}

std::int64_t ConfigNode::integer(std::string_view key, std::int64_t min, std::int64_t max) {
  YAML::Node v;
  if (!fetch(key, v, true)) return min;
  long long value = 0;
  if (!v.IsScalar() || !YAML::convert<long long>::decode(v, value)) {
    error(key, "expected an integer in [" + std::to_string(min) + ", " + std::to_string(max) + "], got " + quoted(v));
    return min;
  }
  if (value < min || value > max) {
    error(key, "expected an integer in [" + std::to_string(min) + ", " + std::to_string(max) + "], got " +
                   std::to_string(value));
    return min;
  }
  return value;
}

std::int64_t ConfigNode::integer_or(std::string_view key, std::int64_t fallback, std::int64_t min, std::int64_t max) {
  if (!has(key)) {
    used_.emplace_back(key);
    return fallback;
  }
  return integer(key, min, max);
}

bool ConfigNode::boolean(std::string_view key) {
  YAML::Node v;
  if (!fetch(key, v, true)) return false;
  bool value = false;
  if (!v.IsScalar() || !YAML::convert<bool>::decode(v, value)) {
    error(key, "expected true or false, got " + quoted(v));
    return false;
  }
  return value;
}

bool ConfigNode::boolean_or(std::string_view key, bool fallback) {
  if (!has(key)) {
    used_.emplace_back(key);
    return fallback;
  }
  return boolean(key);
}

std::string ConfigNode::text(std::string_view key) {
  YAML::Node v;
  if (!fetch(key, v, true)) return {};
  if (!v.IsScalar()) {
    error(key, "expected a text value, got " + quoted(v));
    return {};
  }
  return v.Scalar();
}

std::string ConfigNode::text_or(std::string_view key, std::string_view fallback) {
  if (!has(key)) {
    used_.emplace_back(key);
    return std::string(fallback);
  }
  return text(key);
}

int ConfigNode::choice(std::string_view key, std::initializer_list<std::string_view> choices) {
  YAML::Node v;
  if (!fetch(key, v, true)) return 0;
  int index = 0;
  for (std::string_view c : choices) {
    if (v.IsScalar() && v.Scalar() == c) return index;
    ++index;
  }
  std::string expected;
  for (std::string_view c : choices) expected += (expected.empty() ? "" : ", ") + std::string(c);
  error(key, "expected one of {" + expected + "}, got " + quoted(v));
  return 0;
}

int ConfigNode::choice_or(std::string_view key, int fallback, std::initializer_list<std::string_view> choices) {
  if (!has(key)) {
    used_.emplace_back(key);
    return fallback;
  }
  return choice(key, choices);
}

std::vector<double> ConfigNode::numbers(std::string_view key, int count, double min, double max) {
  std::vector<double> out;
  YAML::Node v;
  if (!fetch(key, v, true)) return std::vector<double>(count > 0 ? static_cast<std::size_t>(count) : 0U, 0.0);
  const std::string expected = (count >= 0 ? std::to_string(count) + " numbers" : std::string("numbers")) +
                               " in [" + format_number(min) + ", " + format_number(max) + "]";
  if (!v.IsSequence() || (count >= 0 && v.size() != static_cast<std::size_t>(count))) {
    error(key, "expected a sequence of " + expected + ", got " +
                   (v.IsSequence() ? std::to_string(v.size()) + " elements" : quoted(v)));
    return std::vector<double>(count > 0 ? static_cast<std::size_t>(count) : 0U, 0.0);
  }
  for (std::size_t i = 0; i < v.size(); ++i) {
    double value = 0.0;
    if (!v[i].IsScalar() || !YAML::convert<double>::decode(v[i], value) || !std::isfinite(value) || value < min ||
        value > max) {
      file_->record(line_of(v[i]), where(key) + "[" + std::to_string(i) + "]: expected " + expected + ", got " +
                                       quoted(v[i]));
      value = 0.0;
    }
    out.push_back(value);
  }
  return out;
}

std::vector<std::string> ConfigNode::texts_or_empty(std::string_view key) {
  std::vector<std::string> out;
  if (!has(key)) {
    used_.emplace_back(key);
    return out;
  }
  YAML::Node v;
  if (!fetch(key, v, true)) return out;
  if (!v.IsSequence()) {
    error(key, "expected a sequence of names, got " + quoted(v));
    return out;
  }
  for (std::size_t i = 0; i < v.size(); ++i) {
    if (!v[i].IsScalar() || v[i].Scalar().empty()) {
      file_->record(line_of(v[i]), where(key) + "[" + std::to_string(i) + "]: expected a name, got " + quoted(v[i]));
      continue;
    }
    out.push_back(v[i].Scalar());
  }
  return out;
}

std::string ConfigNode::path(std::string_view key) {
  std::string p = text(key);
  if (p.empty() || std::filesystem::path(p).is_absolute()) return p;
  return (std::filesystem::path(file_->directory()) / p).lexically_normal().string();
}

std::string ConfigNode::path_or(std::string_view key, std::string_view fallback) {
  if (!has(key)) {
    used_.emplace_back(key);
    return std::string(fallback);
  }
  return path(key);
}

void ConfigNode::finish() {
  if (!file_->ok() || !node_->IsMap()) return;
  for (const auto& entry : *node_) {
    const std::string key = entry.first.Scalar();
    if (std::find(used_.begin(), used_.end(), key) == used_.end()) {
      file_->record(line_of(entry.first), where(key) + ": unknown key (check its spelling and section)");
      return;
    }
  }
}

}  // namespace cairn::app
