// cairn-can: the user's view of CAN logs (ground-side tool).
//
//   cairn-can decode --dbc FILE [--json] [--validate] [LOG]   decode a candump -L log (stdin without LOG)
//   cairn-can dump [LOG]                                       re-print what the candump parser read
//   cairn-can encode --dbc FILE [--seal] [TEXT]                the inverse of decode: text lines -> candump -L
//
// decode prints one line per decoded frame, "(<t>) <iface> <ID> <MESSAGE> SIGNAL=value ...", or with --json
// one object per frame {"t":..,"id":..,"name":..,"signals":{..}}. Frames it cannot decode are counted on
// stderr at the end. Malformed lines are reported as FILE:LINE on stderr. Exit status: 0 ok, 1 the input had
// malformed lines, 2 usage or DBC errors.
#include <charconv>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iostream>
#include <memory>
#include <sstream>
#include <string>
#include <string_view>

#include "cairn/candump/candump.hpp"
#include "cairn/odometry/dbc.hpp"
#include "cairn/odometry/frame_validator.hpp"

namespace {

using cairn::Status;
namespace odo = cairn::odometry;
namespace candump = cairn::candump;

constexpr int kExitOk = 0;
constexpr int kExitBadInput = 1;
constexpr int kExitUsage = 2;

int usage() {
  std::fprintf(stderr,
               "usage: cairn-can decode --dbc FILE [--json] [--validate] [LOG]\n"
               "       cairn-can dump [LOG]\n"
               "       cairn-can encode --dbc FILE [--seal] [TEXT]\n"
               "LOG is a candump -L log (read from stdin when absent or '-'). encode reads decode's text output\n"
               "('(<t>) <iface> <ID> <MESSAGE> SIGNAL=value ...') and writes candump -L; --seal fills COUNTER\n"
               "(per message, unless given) and CHECKSUM as docs/can-icd.md defines them.\n");
  return kExitUsage;
}

// Shortest text that reads back as the same double (what cantools/python print).
std::string number(double v) {
  char buf[64];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, r.ptr);
}

// `pad`: candump's zero-padded 10-digit seconds; JSON numbers must not have leading zeros.
std::string timestamp_text(cairn::Timestamp t, int digits, bool pad) {
  digits = digits < 1 || digits > 9 ? 9 : digits;
  const long long ns = t.ns < 0 ? 0 : t.ns;
  long long frac = ns % 1'000'000'000LL;
  for (int i = digits; i < 9; ++i) frac /= 10;
  char buf[300];
  std::snprintf(buf, sizeof buf, "%0*lld.%0*lld", pad ? 10 : 1, ns / 1'000'000'000LL, digits, frac);
  return buf;
}

std::string json_escape(std::string_view s) {
  std::string out;
  for (const char c : s) {
    if (c == '"' || c == '\\') {
      out += '\\';
      out += c;
    } else if (static_cast<unsigned char>(c) < 0x20) {
      char buf[8];
      std::snprintf(buf, sizeof buf, "\\u%04x", static_cast<unsigned>(c));
      out += buf;
    } else {
      out += c;
    }
  }
  return out;
}

// Reads LOG (or stdin) line by line, calling `on_frame` for each frame and reporting malformed lines.
struct LogReader {
  std::string name;
  std::ifstream file;
  std::istream* in = nullptr;
  std::size_t line_no = 0;
  std::size_t malformed = 0;

  bool open(const char* path) {
    if (path == nullptr || std::strcmp(path, "-") == 0) {
      name = "<stdin>";
      in = &std::cin;
      return true;
    }
    name = path;
    file.open(path);
    if (!file) {
      std::fprintf(stderr, "cairn-can: %s: cannot open\n", path);
      return false;
    }
    in = &file;
    return true;
  }

  template <typename F>
  void for_each_frame(F&& on_frame) {
    std::string line;
    while (std::getline(*in, line)) {
      ++line_no;
      cairn::hal::CanFrame frame{};
      candump::IfaceName iface;
      candump::LineDetails details;
      const Status s = candump::parse_line(line, frame, iface, &details);
      if (s == Status::kEmpty) continue;
      if (s != Status::kOk) {
        ++malformed;
        std::fprintf(stderr, "%s:%zu: malformed candump line: %s: '%s'\n", name.c_str(), line_no, details.error,
                     line.c_str());
        continue;
      }
      on_frame(frame, iface, details);
    }
  }
};

// The DBC as decode tables, or null after saying why (with the line number when the parser has one).
std::unique_ptr<odo::DbcTables> load_tables(const char* dbc) {
  auto tables = std::make_unique<odo::DbcTables>();
  odo::DbcParseError err;
  if (odo::load_dbc(dbc, *tables, err) == Status::kOk) return tables;
  if (err.line > 0) {
    std::fprintf(stderr, "%s:%d: %s\n", dbc, err.line, err.message.data());
  } else {
    std::fprintf(stderr, "cairn-can: %s: %s\n", dbc, err.message.data());
  }
  return nullptr;
}

int run_dump(int argc, char** argv) {
  const char* log = nullptr;
  for (int i = 2; i < argc; ++i) {
    if (log != nullptr || (argv[i][0] == '-' && argv[i][1] != '\0')) return usage();
    log = argv[i];
  }
  LogReader reader;
  if (!reader.open(log)) return kExitUsage;
  std::size_t frames = 0;
  reader.for_each_frame([&](const cairn::hal::CanFrame& f, const candump::IfaceName& iface, const candump::LineDetails& d) {
    char buf[candump::kMaxLineLength];
    const std::size_t n = candump::format_line(f, iface.view(), buf, sizeof buf, &d);
    std::fwrite(buf, 1, n, stdout);
    std::fputc('\n', stdout);
    ++frames;
  });
  std::fprintf(stderr, "cairn-can dump: %zu frames, %zu malformed lines\n", frames, reader.malformed);
  return reader.malformed == 0 ? kExitOk : kExitBadInput;
}

int run_decode(int argc, char** argv) {
  const char* dbc = nullptr;
  const char* log = nullptr;
  bool json = false;
  bool validate = false;
  for (int i = 2; i < argc; ++i) {
    const std::string_view a = argv[i];
    if (a == "--dbc" && i + 1 < argc) {
      dbc = argv[++i];
    } else if (a == "--json") {
      json = true;
    } else if (a == "--validate") {
      validate = true;
    } else if (log == nullptr && (a == "-" || a.empty() || a[0] != '-')) {
      log = argv[i];
    } else {
      return usage();
    }
  }
  if (dbc == nullptr) return usage();
  auto tables = load_tables(dbc);
  if (!tables) return kExitUsage;
  auto validator = std::make_unique<odo::FrameValidator>();
  if (validate) {
    odo::FrameValidatorConfig cfg;
    cfg.require_protection = false;
    if (validator->init(*tables, cfg) != Status::kOk) {
      std::fprintf(stderr, "%s: COUNTER/CHECKSUM signals unusable for --validate (need 4-bit and byte-aligned 8-bit)\n", dbc);
      return kExitUsage;
    }
  }
  LogReader reader;
  if (!reader.open(log)) return kExitUsage;
  std::size_t frames = 0;
  std::size_t decoded = 0;
  std::size_t unknown = 0;
  std::size_t not_data = 0;
  std::size_t wrong_length = 0;
  std::size_t rejected = 0;
  std::array<odo::DecodedSignal, odo::kMaxSignalsPerMessage> out{};
  std::string text;
  reader.for_each_frame([&](const cairn::hal::CanFrame& f, const candump::IfaceName& iface, const candump::LineDetails& d) {
    ++frames;
    if (validate && validator->check(f) != odo::FrameVerdict::kAccepted) {
      ++rejected;
      return;
    }
    std::size_t count = 0;
    const odo::MessageDef* m = nullptr;
    const Status s = odo::decode_frame(*tables, f, out, count, &m);
    if (s == Status::kNotFound) {
      ++unknown;
      return;
    }
    if (s != Status::kOk) {
      ++(f.error() || f.remote() ? not_data : wrong_length);
      return;
    }
    ++decoded;
    const std::string t = timestamp_text(f.time, d.fraction_digits, !json);
    text.clear();
    // Appends only: GCC 12 at -O3 raises a false -Wrestrict on chained std::string operator+.
    if (json) {
      text += "{\"t\":";
      text += t;
      text += ",\"id\":";
      text += std::to_string(f.id);
      text += ",\"name\":\"";
      text += json_escape(m->name.view());
      text += "\",\"signals\":{";
      for (std::size_t k = 0; k < count; ++k) {
        if (k > 0) text += ',';
        text += '"';
        text += json_escape(tables->signals[out[k].signal].name.view());
        text += "\":";
        text += number(out[k].value);
      }
      text += "}}";
    } else {
      char id[16];
      std::snprintf(id, sizeof id, f.extended() ? "%08X" : "%03X", f.id);
      text += '(';
      text += t;
      text += ") ";
      text += iface.view();
      text += ' ';
      text += id;
      text += ' ';
      text += m->name.view();
      for (std::size_t k = 0; k < count; ++k) {
        text += ' ';
        text += tables->signals[out[k].signal].name.view();
        text += '=';
        text += number(out[k].value);
      }
    }
    text += '\n';
    std::fwrite(text.data(), 1, text.size(), stdout);
  });
  std::string rejected_text;
  if (validate) {
    rejected_text = ", ";
    rejected_text += std::to_string(rejected);
    rejected_text += " rejected by --validate";
  }
  std::fprintf(stderr,
               "cairn-can decode: %zu frames, %zu decoded, %zu not decoded (%zu unknown id, %zu wrong length, "
               "%zu remote/error%s), %zu malformed lines\n",
               frames, decoded, frames - decoded, unknown, wrong_length, not_data,
               rejected_text.c_str(),
               reader.malformed);
  if (validate) {
    const odo::FrameValidatorCounters& c = validator->counters();
    std::fprintf(stderr,
                 "cairn-can decode: validate: %llu accepted, %llu bad checksum, %llu repeated counter, %llu counter "
                 "jumps, %llu wrong length, %llu frames lost\n",
                 static_cast<unsigned long long>(c.accepted), static_cast<unsigned long long>(c.bad_checksum),
                 static_cast<unsigned long long>(c.repeated_counter), static_cast<unsigned long long>(c.counter_jumps),
                 static_cast<unsigned long long>(c.wrong_length), static_cast<unsigned long long>(c.frames_lost));
  }
  return reader.malformed == 0 ? kExitOk : kExitBadInput;
}


// Reads "(<t>) <iface> <ID> <MESSAGE> SIGNAL=value ..." lines (decode's own text output) and writes candump -L.
bool parse_time_token(std::string_view tok, cairn::Timestamp& t, std::uint8_t& digits) {
  if (tok.size() < 4 || tok.front() != '(' || tok.back() != ')') return false;
  const std::string_view body = tok.substr(1, tok.size() - 2);
  const std::size_t dot = body.find('.');
  if (dot == std::string_view::npos || dot == 0 || dot + 1 >= body.size() || body.size() - dot - 1 > 9) return false;
  long long sec = 0;
  long long frac = 0;
  const auto r1 = std::from_chars(body.data(), body.data() + dot, sec);
  const auto r2 = std::from_chars(body.data() + dot + 1, body.data() + body.size(), frac);
  if (r1.ptr != body.data() + dot || r2.ptr != body.data() + body.size() || sec < 0 || sec > 9'000'000'000LL) return false;
  digits = static_cast<std::uint8_t>(body.size() - dot - 1);
  for (int i = digits; i < 9; ++i) frac *= 10;
  t = cairn::Timestamp::from_ns(sec * 1'000'000'000LL + frac);
  return true;
}

int run_encode(int argc, char** argv) {
  const char* dbc = nullptr;
  const char* input = nullptr;
  bool seal = false;
  for (int i = 2; i < argc; ++i) {
    const std::string_view a = argv[i];
    if (a == "--dbc" && i + 1 < argc) {
      dbc = argv[++i];
    } else if (a == "--seal") {
      seal = true;
    } else if (input == nullptr && (a == "-" || a.empty() || a[0] != '-')) {
      input = argv[i];
    } else {
      return usage();
    }
  }
  if (dbc == nullptr) return usage();
  auto tables = load_tables(dbc);
  if (!tables) return kExitUsage;
  auto sealer = std::make_unique<odo::FrameValidator>();
  odo::FrameValidatorConfig cfg;
  cfg.require_protection = false;
  if (seal && sealer->init(*tables, cfg) != Status::kOk) {
    std::fprintf(stderr, "%s: COUNTER/CHECKSUM signals unusable for --seal\n", dbc);
    return kExitUsage;
  }
  LogReader reader;
  if (!reader.open(input)) return kExitUsage;
  std::array<std::uint8_t, odo::kMaxDbcMessages> next_counter{};
  std::size_t frames = 0;
  std::size_t errors = 0;
  std::string line;
  auto error = [&](const std::string& what) {
    ++errors;
    std::fprintf(stderr, "%s:%zu: %s\n", reader.name.c_str(), reader.line_no, what.c_str());
  };
  while (std::getline(*reader.in, line)) {
    ++reader.line_no;
    std::istringstream fields(line);
    std::string time_tok, iface, id_tok, name;
    if (!(fields >> time_tok) || time_tok[0] == '#') continue;
    cairn::hal::CanFrame frame{};
    candump::LineDetails details;
    if (!parse_time_token(time_tok, frame.time, details.fraction_digits) || !(fields >> iface >> id_tok >> name)) {
      error("expected '(<seconds.fraction>) <iface> <ID> <MESSAGE> SIGNAL=value ...'");
      continue;
    }
    const odo::MessageDef* m = tables->find(name);
    if (m == nullptr) {
      error("message '" + name + "' is not in " + dbc);
      continue;
    }
    unsigned long id = 0;
    const auto r = std::from_chars(id_tok.data(), id_tok.data() + id_tok.size(), id, 16);
    if (r.ptr != id_tok.data() + id_tok.size() || id != m->id) {
      error("id '" + id_tok + "' is not the id of " + name);
      continue;
    }
    std::array<odo::SignalValue, odo::kMaxSignalsPerMessage> values{};
    std::size_t n = 0;
    bool bad = false;
    bool has_counter = false;
    std::string pair;
    while (fields >> pair) {
      const std::size_t eq = pair.find('=');
      const int index = eq == std::string::npos ? -1 : tables->find_signal(*m, std::string_view(pair).substr(0, eq));
      double v = 0.0;
      const char* vb = pair.c_str() + eq + 1;
      const auto vr = index < 0 ? std::from_chars_result{} : std::from_chars(vb, pair.c_str() + pair.size(), v);
      if (index < 0 || vr.ptr != pair.c_str() + pair.size() || vr.ec != std::errc() || n == values.size()) {
        error("expected SIGNAL=value with a signal of " + name + ", got '" + pair + "'");
        bad = true;
        break;
      }
      has_counter = has_counter || tables->signals[static_cast<std::size_t>(index)].name == "COUNTER";
      values[n++] = odo::SignalValue{static_cast<std::uint16_t>(index), v};
    }
    if (bad) continue;
    const Status s = odo::encode_frame(*tables, *m, std::span<const odo::SignalValue>(values.data(), n), frame);
    if (s != Status::kOk) {
      error(std::string("cannot encode ") + name + ": " + cairn::to_string(s) + " (a value outside its signal's range?)");
      continue;
    }
    if (seal) {
      std::uint8_t& counter = next_counter[tables->index_of(*m)];
      if (has_counter) {  // keep the counter the line gives; the checksum is recomputed
        const int ci = tables->find_signal(*m, "COUNTER");
        counter = static_cast<std::uint8_t>(odo::extract_raw(tables->signals[static_cast<std::size_t>(ci)],
                                                             std::span<const std::uint8_t>(frame.data.data(), frame.len)));
      }
      if (sealer->seal(frame, counter) != Status::kOk) {
        error("cannot seal " + name);
        continue;
      }
      counter = static_cast<std::uint8_t>((counter + 1U) % 16U);
    }
    char buf[candump::kMaxLineLength];
    const std::size_t len = candump::format_line(frame, iface, buf, sizeof buf, &details);
    if (len == 0) {
      error("cannot write interface '" + iface + "'");
      continue;
    }
    std::fwrite(buf, 1, len, stdout);
    std::fputc('\n', stdout);
    ++frames;
  }
  std::fprintf(stderr, "cairn-can encode: %zu frames written, %zu bad lines\n", frames, errors);
  return errors == 0 ? kExitOk : kExitBadInput;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) return usage();
  const std::string_view cmd = argv[1];
  if (cmd == "decode") return run_decode(argc, argv);
  if (cmd == "dump") return run_dump(argc, argv);
  if (cmd == "encode") return run_encode(argc, argv);
  return usage();
}
