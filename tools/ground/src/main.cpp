// cairn-ground --listen ADDR:PORT [--serve ADDR:PORT [--keep-serving]] [--tum FILE] [--csv FILE]
//              [--summary FILE.json] [--raw FILE] [--duration S] [--packets N] [--progress]
// Receives cairn telemetry (CCSDS space packets over UDP), checks CRCs and sequence gaps, records poses (TUM) and
// health (CSV), shows a live status line, and prints a summary at exit (SIGINT/SIGTERM, --duration, --packets).
// With --serve it also serves the Open MCT station (tools/ground/station) with live and historical telemetry.
#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <array>
#include <cerrno>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <memory>
#include <vector>
#include <optional>
#include <string>

#include "cairn/ground/ground_station.hpp"
#include "cairn/ground/listen_address.hpp"
#include "cairn/ground/telemetry_dictionary.hpp"
#if CAIRN_GROUND_SERVE
#include "cairn/ground/station_server.hpp"
#else
namespace cairn::ground {
// Built without libwebsockets: --serve is refused at start.
struct StationServer {
  void publish(Packet, double, double, std::vector<double>, std::string) {}
  [[nodiscard]] std::uint16_t port() const { return 0; }
};
}  // namespace cairn::ground
#endif

namespace {

volatile std::sig_atomic_t g_stop = 0;
void on_signal(int) { g_stop = 1; }

constexpr const char* kUsage =
    "usage: cairn-ground --listen ADDR:PORT [--serve ADDR:PORT [--keep-serving]] [--tum FILE] [--csv FILE]\n"
    "                    [--summary FILE.json] [--raw FILE] [--duration SECONDS] [--packets N] [--progress]\n"
    "  --listen    IPv4 address and UDP port to receive on (port 0: any free port, printed at start)\n"
    "  --serve     serve the Open MCT station on this IPv4 address and TCP port (port 0: any free port, printed)\n"
    "  --keep-serving  with --serve: after the stop, write the outputs, then keep serving until the next signal\n"
    "  --tum       write poses as 't x y z qx qy qz qw' lines\n"
    "  --csv       write health packets as CSV\n"
    "  --summary   write the exit summary as JSON\n"
    "  --raw       append every received datagram, byte for byte, to FILE (determinism checks)\n"
    "  --duration  stop after this many seconds\n"
    "  --packets   stop after this many datagrams\n"
    "  --progress  show the live status line even when stdout is not a terminal\n";

struct Options {
  std::string listen;
  std::string serve;
  std::string tum;
  std::string csv;
  std::string summary;
  std::string raw;
  double duration_s = 0;
  std::uint64_t packets = 0;
  bool progress = false;
  bool keep_serving = false;
};

int usage_error(const std::string& message) {
  std::fprintf(stderr, "cairn-ground: %s\n%s", message.c_str(), kUsage);
  return 2;
}

std::optional<Options> parse(int argc, char** argv, int& exit_code) {
  Options o;
  exit_code = 0;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    const auto value = [&](const char* name) -> std::optional<std::string> {
      if (i + 1 >= argc) {
        exit_code = usage_error(std::string(name) + " needs a value");
        return std::nullopt;
      }
      return std::string(argv[++i]);
    };
    if (arg == "--help" || arg == "-h") {
      std::fputs(kUsage, stdout);
      exit_code = 0;
      return std::nullopt;
    } else if (arg == "--progress") {
      o.progress = true;
    } else if (arg == "--keep-serving") {
      o.keep_serving = true;
    } else if (arg == "--listen" || arg == "--serve" || arg == "--tum" || arg == "--csv" || arg == "--summary" ||
               arg == "--raw" ||
               arg == "--duration" || arg == "--packets") {
      const auto v = value(arg.c_str());
      if (!v) return std::nullopt;
      if (arg == "--listen") o.listen = *v;
      if (arg == "--serve") o.serve = *v;
      if (arg == "--tum") o.tum = *v;
      if (arg == "--csv") o.csv = *v;
      if (arg == "--summary") o.summary = *v;
      if (arg == "--raw") o.raw = *v;
      if (arg == "--duration" || arg == "--packets") {
        char* end = nullptr;
        errno = 0;
        const double d = std::strtod(v->c_str(), &end);
        if (errno != 0 || end == v->c_str() || *end != '\0' || !(d > 0) ||
            (arg == "--packets" && d != static_cast<double>(static_cast<std::uint64_t>(d)))) {
          exit_code = usage_error(arg + " '" + *v + "': expected a positive " +
                                  (arg == "--packets" ? "integer" : "number of seconds"));
          return std::nullopt;
        }
        if (arg == "--duration") o.duration_s = d;
        if (arg == "--packets") o.packets = static_cast<std::uint64_t>(d);
      }
    } else {
      exit_code = usage_error("unknown argument '" + arg + "'");
      return std::nullopt;
    }
  }
  if (o.listen.empty()) {
    exit_code = usage_error("--listen ADDR:PORT is required");
    return std::nullopt;
  }
  if (o.keep_serving && o.serve.empty()) {
    exit_code = usage_error("--keep-serving needs --serve ADDR:PORT");
    return std::nullopt;
  }
  return o;
}

#if CAIRN_GROUND_SERVE
// Where the station's files are: CAIRN_STATION_DIR and CAIRN_OPENMCT_DIR override the source tree's folders.
std::string station_dir() {
  const char* env = std::getenv("CAIRN_STATION_DIR");
  return env != nullptr ? env : CAIRN_STATION_DEFAULT_DIR;
}
std::string openmct_dir() {
  const char* env = std::getenv("CAIRN_OPENMCT_DIR");
  return env != nullptr ? env : CAIRN_OPENMCT_DEFAULT_DIR;
}

#endif

std::string serve_host_of(const cairn::ground::ListenAddress& address) {
  in_addr ip{};
  ip.s_addr = htonl(address.ipv4_host_order);
  char host[INET_ADDRSTRLEN] = "?";
  inet_ntop(AF_INET, &ip, host, sizeof host);
  return host;
}

double unix_ms() {
  return std::chrono::duration<double, std::milli>(std::chrono::system_clock::now().time_since_epoch()).count();
}

// Turns decoded packets and the ground's counters into station records (through the dictionary's table).
struct Publisher {
  cairn::ground::StationServer* server;
  double last_met_s = 0;
  std::chrono::steady_clock::time_point last_packet{};
  std::chrono::steady_clock::time_point last_ground{};

  void packet(const cairn::telemetry::DecodedPacket* p, const cairn::ground::GroundSummary& summary) {
    using cairn::ground::Packet;
    if (server == nullptr || p == nullptr) return;
    last_packet = std::chrono::steady_clock::now();
    last_met_s = static_cast<double>(p->time.ns) * 1e-9;
    Packet kind = Packet::kEvent;
    switch (p->apid) {
      case cairn::telemetry::Apid::kPose: kind = Packet::kPose; break;
      case cairn::telemetry::Apid::kHealth: kind = Packet::kHealth; break;
      case cairn::telemetry::Apid::kEvents: kind = Packet::kEvent; break;
      case cairn::telemetry::Apid::kMap: kind = Packet::kMap; break;
    }
    publish(kind, cairn::ground::ValueSource{p, &summary, true},
            kind == Packet::kMap ? cairn::ground::map_entries_json(p->map) : std::string());
  }
  // The link counters at 1 Hz; the link is up while a packet came within the last 2 s (health comes at 1 Hz).
  void ground(const cairn::ground::GroundSummary& summary) {
    if (server == nullptr) return;
    const auto now = std::chrono::steady_clock::now();
    if (now - last_ground < std::chrono::seconds(1)) return;
    last_ground = now;
    publish(cairn::ground::Packet::kGround,
            cairn::ground::ValueSource{nullptr, &summary, now - last_packet < std::chrono::seconds(2)});
  }
  void publish(cairn::ground::Packet kind, const cairn::ground::ValueSource& source, std::string extra = {}) {
    const auto& points = cairn::ground::telemetry_dictionary();
    const auto& indices = cairn::ground::points_of(kind);
    std::vector<double> values(indices.size());
    for (std::size_t i = 0; i < indices.size(); ++i) values[i] = points[indices[i]].read(source);
    server->publish(kind, unix_ms(), last_met_s, std::move(values), std::move(extra));
  }
};

std::FILE* open_output(const std::string& path, const char* what) {
  if (path.empty()) return nullptr;
  std::FILE* f = std::fopen(path.c_str(), "w");
  if (f == nullptr) std::fprintf(stderr, "cairn-ground: cannot write %s file '%s': %s\n", what, path.c_str(), std::strerror(errno));
  return f;
}

}  // namespace

int main(int argc, char** argv) {
  int exit_code = 0;
  const std::optional<Options> options = parse(argc, argv, exit_code);
  if (!options) return exit_code;
  std::string error;
  const auto address = cairn::ground::parse_listen_address(options->listen, error);
  if (!address) return usage_error("bad --listen address: " + error);
  std::optional<cairn::ground::ListenAddress> serve_address;
  if (!options->serve.empty()) {
    serve_address = cairn::ground::parse_listen_address(options->serve, error);
    if (!serve_address) return usage_error("bad --serve address: " + error);
  }

  // Installed before the "listening" line, so that a SIGINT right after it still gives a summary.
  struct sigaction act{};
  act.sa_handler = on_signal;
  sigemptyset(&act.sa_mask);
  sigaction(SIGINT, &act, nullptr);
  sigaction(SIGTERM, &act, nullptr);

  const int fd = socket(AF_INET, SOCK_DGRAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
  if (fd < 0) {
    std::fprintf(stderr, "cairn-ground: socket(): %s\n", std::strerror(errno));
    return 1;
  }
  int rcvbuf = 4 << 20;  // absorb bursts at high pose rates; the kernel caps it at rmem_max
  (void)setsockopt(fd, SOL_SOCKET, SO_RCVBUF, &rcvbuf, sizeof rcvbuf);
  sockaddr_in sa{};
  sa.sin_family = AF_INET;
  sa.sin_port = htons(address->port);
  sa.sin_addr.s_addr = htonl(address->ipv4_host_order);
  if (bind(fd, reinterpret_cast<const sockaddr*>(&sa), sizeof sa) != 0) {
    std::fprintf(stderr, "cairn-ground: cannot listen on %s: %s\n", options->listen.c_str(), std::strerror(errno));
    close(fd);
    return 1;
  }
  socklen_t len = sizeof sa;
  getsockname(fd, reinterpret_cast<sockaddr*>(&sa), &len);
  char host[INET_ADDRSTRLEN] = "?";
  inet_ntop(AF_INET, &sa.sin_addr, host, sizeof host);
  std::fprintf(stderr, "cairn-ground: listening on %s:%u\n", host, ntohs(sa.sin_port));
  std::fflush(stderr);

  std::FILE* tum = open_output(options->tum, "TUM");
  std::FILE* csv = open_output(options->csv, "CSV");
  std::FILE* raw = open_output(options->raw, "raw");
  if ((!options->tum.empty() && tum == nullptr) || (!options->csv.empty() && csv == nullptr) ||
      (!options->raw.empty() && raw == nullptr)) {
    close(fd);
    return 1;
  }
  // Datagrams are appended as received; CCSDS packets carry their own length, so the file splits again.
  const auto record = [raw](const std::uint8_t* data, ssize_t n) {
    if (raw != nullptr && n > 0) std::fwrite(data, 1, static_cast<std::size_t>(n), raw);
  };

  std::unique_ptr<cairn::ground::StationServer> server;
  if (serve_address) {
#if !CAIRN_GROUND_SERVE
    std::fprintf(stderr, "cairn-ground: --serve: this build has no libwebsockets (toolchain/run setup installs it)\n");
    close(fd);
    return 1;
#else
    cairn::ground::StationServerConfig config;
    config.address = serve_host_of(*serve_address);
    config.port = serve_address->port;
    config.station_dir = station_dir();
    config.openmct_dir = openmct_dir();
    server = cairn::ground::StationServer::start(config, error);
    if (!server) {
      std::fprintf(stderr, "cairn-ground: %s\n", error.c_str());
      close(fd);
      return 1;
    }
    std::fprintf(stderr, "cairn-ground: serving http://%s:%u/\n", config.address.c_str(), server->port());
    std::fflush(stderr);
#endif
  }
  Publisher publisher{server.get()};

  cairn::ground::GroundStation station(tum, csv);
  const bool live = options->progress || isatty(STDOUT_FILENO) == 1;
  using Clock = std::chrono::steady_clock;
  const auto start = Clock::now();
  auto last_status = start - std::chrono::seconds(1);
  std::array<std::uint8_t, 65536> buffer{};
  bool done = false;
  while (!done && g_stop == 0) {
    pollfd p{fd, POLLIN, 0};
    const int ready = poll(&p, 1, 100);
    if (ready < 0 && errno != EINTR) {
      std::fprintf(stderr, "\ncairn-ground: poll(): %s\n", std::strerror(errno));
      break;
    }
    // Drain everything queued before looking at the clock again.
    while (ready > 0 && !done) {
      const ssize_t n = recv(fd, buffer.data(), buffer.size(), 0);
      if (n < 0) {
        if (errno != EAGAIN && errno != EWOULDBLOCK && errno != EINTR) {
          std::fprintf(stderr, "\ncairn-ground: recv(): %s\n", std::strerror(errno));
        }
        break;
      }
      record(buffer.data(), n);
      publisher.packet(station.on_datagram(std::span<const std::uint8_t>(buffer.data(), static_cast<std::size_t>(n))),
                       station.summary());
      if (options->packets > 0 && station.summary().datagrams >= options->packets) done = true;
    }
    const auto now = Clock::now();
    if (options->duration_s > 0 && std::chrono::duration<double>(now - start).count() >= options->duration_s) {
      done = true;
    }
    publisher.ground(station.summary());
    if (live && now - last_status >= std::chrono::milliseconds(250)) {
      std::printf("\r%-100s", station.status_line().c_str());
      std::fflush(stdout);
      last_status = now;
    }
  }
  // Datagrams already queued when a signal or --duration ended the run were sent before the stop: count them.
  for (int i = 0; i < 100000 && (options->packets == 0 || station.summary().datagrams < options->packets); ++i) {
    const ssize_t n = recv(fd, buffer.data(), buffer.size(), 0);
    if (n < 0) break;
    record(buffer.data(), n);
    publisher.packet(station.on_datagram(std::span<const std::uint8_t>(buffer.data(), static_cast<std::size_t>(n))),
                     station.summary());
  }
  if (live) std::printf("\r%-100s\n", station.status_line().c_str());
  close(fd);
  if (tum != nullptr) std::fclose(tum);
  if (csv != nullptr) std::fclose(csv);
  if (raw != nullptr) std::fclose(raw);

  std::fputs(station.summary_text().c_str(), stdout);
  std::fflush(stdout);
  if (!options->summary.empty()) {
    std::ofstream out(options->summary);
    out << station.summary_json().dump(2) << "\n";
    if (!out) {
      std::fprintf(stderr, "cairn-ground: cannot write summary '%s'\n", options->summary.c_str());
      return 1;
    }
  }
  if (server && options->keep_serving) {
    // The run's outputs are complete; the page keeps what was recorded until the next signal.
    std::fprintf(stderr, "cairn-ground: run ended, outputs written; still serving http://%s:%u/ (Ctrl-C ends)\n",
                 serve_host_of(*serve_address).c_str(), server->port());
    std::fflush(stderr);
    g_stop = 0;
    while (g_stop == 0) {
      usleep(200'000);
      publisher.ground(station.summary());
    }
  }
  return 0;
}
