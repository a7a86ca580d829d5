// The DBC's tokens, read from one statement (init-time code).
#include <charconv>

#include "dbc_parser.hpp"

namespace cairn::odometry::detail {

bool is_space(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\n' || c == '\f' || c == '\v'; }
bool is_ident_char(char c) {
  return (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '_';
}

void LineCursor::skip_space() {
  while (pos_ < s_.size() && is_space(s_[pos_])) ++pos_;
}

bool LineCursor::at_end() {
  skip_space();
  return pos_ >= s_.size();
}

char LineCursor::peek() {
  skip_space();
  return pos_ < s_.size() ? s_[pos_] : '\0';
}

bool LineCursor::accept(char c) {
  if (peek() != c) return false;
  ++pos_;
  return true;
}

std::string_view LineCursor::identifier() {
  skip_space();
  const std::size_t b = pos_;
  while (pos_ < s_.size() && is_ident_char(s_[pos_])) ++pos_;
  return s_.substr(b, pos_ - b);
}

std::string_view LineCursor::number_text() {
  skip_space();
  const std::size_t b = pos_;
  while (pos_ < s_.size()) {
    const char c = s_[pos_];
    const bool exp_sign = (c == '+' || c == '-') && pos_ > b && (s_[pos_ - 1] == 'e' || s_[pos_ - 1] == 'E');
    if ((c >= '0' && c <= '9') || c == '.' || c == 'e' || c == 'E' || ((c == '+' || c == '-') && pos_ == b) ||
        exp_sign) {
      ++pos_;
    } else {
      break;
    }
  }
  return s_.substr(b, pos_ - b);
}

bool LineCursor::unsigned_integer(std::uint64_t& v) {
  skip_space();
  const char* b = s_.data() + pos_;
  const char* e = s_.data() + s_.size();
  const auto r = std::from_chars(b, e, v);
  if (r.ec != std::errc() || r.ptr == b) return false;
  pos_ += static_cast<std::size_t>(r.ptr - b);
  return true;
}

bool LineCursor::real(double& v) {
  std::string_view t = number_text();
  if (!t.empty() && t.front() == '+') t.remove_prefix(1);
  if (t.empty()) return false;
  const auto r = std::from_chars(t.data(), t.data() + t.size(), v);
  return r.ec == std::errc() && r.ptr == t.data() + t.size();
}

bool LineCursor::quoted(std::string_view& out) {
  if (!accept('"')) return false;
  const std::size_t b = pos_;
  while (pos_ < s_.size() && s_[pos_] != '"') {
    if (s_[pos_] == '\\' && pos_ + 1 < s_.size()) ++pos_;  // an escaped quote stays inside the string
    ++pos_;
  }
  if (pos_ >= s_.size()) return false;
  out = s_.substr(b, pos_ - b);
  ++pos_;
  return true;
}

}  // namespace cairn::odometry::detail
