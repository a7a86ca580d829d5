#include "cairn/ground/station_server.hpp"

#include <libwebsockets.h>
#include <sys/stat.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <deque>
#include <map>
#include <mutex>
#include <thread>

namespace cairn::ground {

namespace {

struct Record {
  double utc_ms;
  double met_s;
  std::vector<double> values;
  std::string extra;
};

void append_number(std::string& out, double v) {
  if (!std::isfinite(v)) {
    out += "null";
    return;
  }
  char buf[32];
  // Integers print exactly (counters up to 2^53); others with the 9 digits an f32 needs and the 17 of an f64.
  if (v == std::floor(v) && std::fabs(v) < 9.007199254740992e15) {
    std::snprintf(buf, sizeof buf, "%.0f", v);
  } else {
    std::snprintf(buf, sizeof buf, "%.17g", v);
  }
  out += buf;
}

// The HTTP session of one /api request: the body is built at once and written in chunks.
struct HttpSession {
  std::string* body;
  std::size_t sent;
};

// One WebSocket client: the index of the next live message it has to get.
struct WsSession {
  std::uint64_t next;
};

constexpr std::size_t kLiveBacklog = 8192;        // messages kept for slow clients, then they skip ahead
constexpr std::size_t kRecordsPerMessage = 64;    // records batched into one WebSocket message
constexpr std::size_t kMaxHistoryPoints = 50000;  // a history answer is thinned to at most this many records

}  // namespace

struct StationServer::Impl {
  StationServerConfig config;
  lws_context* context = nullptr;
  lws_vhost* vhost = nullptr;
  std::uint16_t port = 0;
  std::thread service;
  std::atomic<bool> stop{false};

  std::mutex mutex;  // guards everything below
  std::array<std::deque<Record>, kPacketKinds> history;
  std::deque<std::string> live;  // record JSON texts
  std::uint64_t live_base = 0;   // index of live.front()

  lws_protocols protocols[3]{};
  lws_http_mount mount_api{};
  lws_http_mount mount_openmct{};
  lws_http_mount mount_station{};
  std::vector<lws_protocol_vhost_options> mimetypes;

  std::string answer(const std::string& path, lws* wsi);
  std::string history_json(const std::string& key, double start, double end);
};

std::string record_json(Packet packet, double utc_ms, double met_s, const std::vector<double>& values,
                        const std::string& only, const std::string& extra) {
  const auto& points = telemetry_dictionary();
  const auto& indices = points_of(packet);
  std::string out = "{\"packet\":\"";
  out += to_string(packet);
  out += "\",\"utc\":";
  append_number(out, utc_ms);
  out += ",\"met\":";
  append_number(out, met_s);
  for (std::size_t i = 0; i < indices.size() && i < values.size(); ++i) {
    const DictionaryPoint& p = points[indices[i]];
    if ((!only.empty() && p.key != only) || p.format == "array") continue;
    out += ",\"";
    out += p.key;
    out += "\":";
    append_number(out, values[i]);
    if (packet == Packet::kEvent && p.key == "event.event_id") {
      out += ",\"event.name\":\"" + event_name(static_cast<std::uint16_t>(values[i])) + "\"";
    }
  }
  if (!extra.empty() && only.empty()) out += "," + extra;
  out += "}";
  return out;
}

std::string StationServer::Impl::history_json(const std::string& key, double start, double end) {
  // key: a point key, or a packet name for every point of that packet.
  std::optional<Packet> packet;
  std::string only;
  for (std::size_t k = 0; k < kPacketKinds; ++k) {
    if (key == to_string(static_cast<Packet>(k))) packet = static_cast<Packet>(k);
  }
  if (!packet) {
    for (const DictionaryPoint& p : telemetry_dictionary()) {
      if (p.key == key) {
        packet = p.packet;
        only = key;
      }
    }
  }
  if (!packet) return "[]";
  std::lock_guard lock(mutex);
  const auto& records = history[static_cast<std::size_t>(*packet)];
  const auto first =
      std::lower_bound(records.begin(), records.end(), start, [](const Record& r, double t) { return r.utc_ms < t; });
  const auto last = std::upper_bound(first, records.end(), end, [](double t, const Record& r) { return t < r.utc_ms; });
  const auto count = static_cast<std::size_t>(std::distance(first, last));
  const std::size_t stride = count > kMaxHistoryPoints ? (count + kMaxHistoryPoints - 1) / kMaxHistoryPoints : 1;
  std::string out = "[";
  std::size_t n = 0;
  for (auto it = first; it < last; it += static_cast<std::ptrdiff_t>(std::min<std::size_t>(stride, last - it))) {
    if (n++ > 0) out += ",";
    out += record_json(*packet, it->utc_ms, it->met_s, it->values, only, it->extra);
  }
  out += "]";
  return out;
}

std::string StationServer::Impl::answer(const std::string& path, lws* wsi) {
  if (path == "/dictionary") return dictionary_json().dump();
  if (path == "/history") {
    // Each argument's value (the returned pointer; the buffer holds "name=value"); an empty bound is open.
    char key_buf[160] = "";
    char start_buf[64] = "";
    char end_buf[64] = "";
    const char* key = lws_get_urlarg_by_name(wsi, "key=", key_buf, sizeof key_buf);
    const char* start = lws_get_urlarg_by_name(wsi, "start=", start_buf, sizeof start_buf);
    const char* end = lws_get_urlarg_by_name(wsi, "end=", end_buf, sizeof end_buf);
    if (key == nullptr) return "[]";
    const double t0 = start != nullptr && *start != '\0' ? std::atof(start) : -1e300;
    const double t1 = end != nullptr && *end != '\0' ? std::atof(end) : 1e300;
    return history_json(key, t0, t1);
  }
  return {};
}

namespace {

StationServer::Impl* impl_of(lws* wsi) {
  return static_cast<StationServer::Impl*>(lws_context_user(lws_get_context(wsi)));
}

int callback_api(lws* wsi, lws_callback_reasons reason, void* user, void* in, std::size_t len) {
  auto* session = static_cast<HttpSession*>(user);
  switch (reason) {
    case LWS_CALLBACK_HTTP: {
      const std::string path(static_cast<const char*>(in), len > 0 ? std::strlen(static_cast<const char*>(in)) : 0);
      std::string body = impl_of(wsi)->answer(path, wsi);
      const bool found = !body.empty();
      if (!found) body = "{\"error\":\"not found\"}";
      session->body = new std::string(std::move(body));
      session->sent = 0;
      std::uint8_t buf[LWS_PRE + 512];
      std::uint8_t* start = &buf[LWS_PRE];
      std::uint8_t* p = start;
      std::uint8_t* end = &buf[sizeof buf - 1];
      if (lws_add_http_common_headers(wsi, found ? HTTP_STATUS_OK : HTTP_STATUS_NOT_FOUND, "application/json",
                                      session->body->size(), &p, end) != 0 ||
          lws_add_http_header_by_token(wsi, WSI_TOKEN_HTTP_CACHE_CONTROL,
                                       reinterpret_cast<const unsigned char*>("no-store"), 8, &p, end) != 0 ||
          lws_finalize_write_http_header(wsi, start, &p, end) != 0) {
        return 1;
      }
      lws_callback_on_writable(wsi);
      return 0;
    }
    case LWS_CALLBACK_HTTP_WRITEABLE: {
      if (session->body == nullptr) break;
      constexpr std::size_t kChunk = 32768;
      std::vector<std::uint8_t> buf(LWS_PRE + kChunk);
      const std::size_t n = std::min(kChunk, session->body->size() - session->sent);
      std::memcpy(buf.data() + LWS_PRE, session->body->data() + session->sent, n);
      session->sent += n;
      const bool final = session->sent >= session->body->size();
      const lws_write_protocol kind = final ? LWS_WRITE_HTTP_FINAL : LWS_WRITE_HTTP;
      if (lws_write(wsi, buf.data() + LWS_PRE, n, kind) != static_cast<int>(n)) return 1;
      if (final) {
        delete session->body;
        session->body = nullptr;
        return lws_http_transaction_completed(wsi) != 0 ? -1 : 0;
      }
      lws_callback_on_writable(wsi);
      return 0;
    }
    case LWS_CALLBACK_CLOSED_HTTP:
    case LWS_CALLBACK_HTTP_DROP_PROTOCOL:
      if (session != nullptr) {
        delete session->body;
        session->body = nullptr;
      }
      break;
    default: break;
  }
  return lws_callback_http_dummy(wsi, reason, user, in, len);
}

int callback_live(lws* wsi, lws_callback_reasons reason, void* user, void*, std::size_t) {
  auto* session = static_cast<WsSession*>(user);
  StationServer::Impl* impl = impl_of(wsi);
  switch (reason) {
    case LWS_CALLBACK_ESTABLISHED: {
      // A new client starts with what arrives from now on; it asks /api/history for the past.
      std::lock_guard lock(impl->mutex);
      session->next = impl->live_base + impl->live.size();
      break;
    }
    case LWS_CALLBACK_EVENT_WAIT_CANCELLED:
      lws_callback_on_writable_all_protocol(lws_get_context(wsi), lws_get_protocol(wsi));
      break;
    case LWS_CALLBACK_SERVER_WRITEABLE: {
      std::string message = "[";
      bool more = false;
      {
        std::lock_guard lock(impl->mutex);
        session->next = std::max(session->next, impl->live_base);
        const std::uint64_t end = impl->live_base + impl->live.size();
        std::size_t n = 0;
        while (session->next < end && n < kRecordsPerMessage) {
          if (n++ > 0) message += ",";
          message += impl->live[session->next - impl->live_base];
          ++session->next;
        }
        if (n == 0) return 0;
        more = session->next < end;
      }
      message += "]";
      std::vector<std::uint8_t> buf(LWS_PRE + message.size());
      std::memcpy(buf.data() + LWS_PRE, message.data(), message.size());
      if (lws_write(wsi, buf.data() + LWS_PRE, message.size(), LWS_WRITE_TEXT) < static_cast<int>(message.size())) {
        return -1;
      }
      if (more) lws_callback_on_writable(wsi);
      break;
    }
    default: break;
  }
  return 0;
}

bool is_directory(const std::string& path) {
  struct stat st {};
  return stat(path.c_str(), &st) == 0 && S_ISDIR(st.st_mode);
}

}  // namespace

StationServer::StationServer(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}

std::unique_ptr<StationServer> StationServer::start(const StationServerConfig& config, std::string& error) {
  for (const std::string* dir : {&config.station_dir, &config.openmct_dir}) {
    if (!is_directory(*dir)) {
      error = "no folder '" + *dir + "'" +
              (dir == &config.openmct_dir ? " (Open MCT is installed by toolchain/run setup)" : "");
      return nullptr;
    }
  }
  auto impl = std::make_unique<Impl>();
  impl->config = config;
  Impl& s = *impl;
  s.protocols[0] = {"http", callback_api, sizeof(HttpSession), 0, 0, nullptr, 0};
  s.protocols[1] = {"cairn-telemetry", callback_live, sizeof(WsSession), 4096, 0, nullptr, 0};
  s.protocols[2] = {nullptr, nullptr, 0, 0, 0, nullptr, 0};

  // lws knows .html, .js, .css, .png, .svg and fonts; these it does not.
  static const std::array<std::pair<const char*, const char*>, 5> extra{{{".json", "application/json"},
                                                                         {".map", "application/json"},
                                                                         {".mjs", "text/javascript"},
                                                                         {".woff2", "font/woff2"},
                                                                         {".md", "text/plain; charset=utf-8"}}};
  s.mimetypes.resize(extra.size());
  for (std::size_t i = 0; i < extra.size(); ++i) {
    s.mimetypes[i] = {i + 1 < extra.size() ? &s.mimetypes[i + 1] : nullptr, nullptr, extra[i].first, extra[i].second};
  }
  s.mount_station.mountpoint = "/";
  s.mount_station.mountpoint_len = 1;
  s.mount_station.origin = s.config.station_dir.c_str();
  s.mount_station.def = "index.html";
  s.mount_station.origin_protocol = LWSMPRO_FILE;
  s.mount_station.extra_mimetypes = s.mimetypes.data();
  s.mount_station.mount_next = &s.mount_openmct;
  s.mount_openmct.mountpoint = "/openmct";
  s.mount_openmct.mountpoint_len = 8;
  s.mount_openmct.origin = s.config.openmct_dir.c_str();
  s.mount_openmct.origin_protocol = LWSMPRO_FILE;
  s.mount_openmct.extra_mimetypes = s.mimetypes.data();
  s.mount_openmct.mount_next = &s.mount_api;
  s.mount_api.mountpoint = "/api";
  s.mount_api.mountpoint_len = 4;
  s.mount_api.protocol = "http";
  s.mount_api.origin_protocol = LWSMPRO_CALLBACK;

  lws_set_log_level(LLL_ERR, nullptr);
  lws_context_creation_info info{};
  info.port = config.port;
  info.iface = s.config.address.c_str();
  info.protocols = s.protocols;
  info.mounts = &s.mount_station;
  info.user = &s;
  info.options = LWS_SERVER_OPTION_DISABLE_IPV6;
  s.context = lws_create_context(&info);
  if (s.context == nullptr) {
    error = "cannot serve on " + config.address + ":" + std::to_string(config.port);
    return nullptr;
  }
  s.vhost = lws_get_vhost_by_name(s.context, "default");
  const int port = s.vhost != nullptr ? lws_get_vhost_listen_port(s.vhost) : -1;
  if (port <= 0) {
    lws_context_destroy(s.context);
    error = "cannot serve on " + config.address + ":" + std::to_string(config.port);
    return nullptr;
  }
  s.port = static_cast<std::uint16_t>(port);
  s.service = std::thread([&s] {
    while (!s.stop.load()) {
      if (lws_service(s.context, 0) < 0) break;
    }
  });
  return std::unique_ptr<StationServer>(new StationServer(std::move(impl)));
}

StationServer::~StationServer() {
  impl_->stop.store(true);
  lws_cancel_service(impl_->context);
  if (impl_->service.joinable()) impl_->service.join();
  lws_context_destroy(impl_->context);
}

std::uint16_t StationServer::port() const noexcept {
  return impl_->port;
}

void StationServer::publish(Packet packet, double utc_ms, double met_s, std::vector<double> values, std::string extra) {
  std::string text = record_json(packet, utc_ms, met_s, values, {}, extra);
  {
    std::lock_guard lock(impl_->mutex);
    auto& records = impl_->history[static_cast<std::size_t>(packet)];
    records.push_back({utc_ms, met_s, std::move(values), std::move(extra)});
    while (records.size() > impl_->config.history_per_packet) records.pop_front();
    impl_->live.push_back(std::move(text));
    while (impl_->live.size() > kLiveBacklog) {
      impl_->live.pop_front();
      ++impl_->live_base;
    }
  }
  lws_cancel_service(impl_->context);
}

}  // namespace cairn::ground
