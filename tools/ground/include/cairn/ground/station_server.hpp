#pragma once
// StationServer: the Open MCT station's web server inside cairn-ground (libwebsockets). It serves the station page
// (tools/ground/station) and Open MCT (toolchain/node/node_modules/openmct/dist) from disk, the dictionary and
// historical queries as JSON over HTTP, and live telemetry over a WebSocket. Values come decoded: the page never
// sees CCSDS bytes. It runs its own service thread; publish() may be called from any thread.
#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "cairn/ground/telemetry_dictionary.hpp"

namespace cairn::ground {

struct StationServerConfig {
  std::string address = "127.0.0.1";        // IPv4 address to serve on
  std::uint16_t port = 0;                   // 0: any free port
  std::string station_dir;                  // index.html and the plugin's files
  std::string openmct_dir;                  // Open MCT's dist folder
  std::size_t history_per_packet = 100000;  // records kept per packet kind; the oldest go first
};

class StationServer {
 public:
  // Null with a reason in `error` when the address cannot be bound or a folder is missing.
  [[nodiscard]] static std::unique_ptr<StationServer> start(const StationServerConfig& config, std::string& error);
  ~StationServer();
  StationServer(const StationServer&) = delete;
  StationServer& operator=(const StationServer&) = delete;

  [[nodiscard]] std::uint16_t port() const noexcept;
  // One record: its packet kind, the ground receive time (Unix ms), the rover time (s, from the CUC time) and the
  // values of points_of(packet), in that order. Stored for history and sent to every live client.
  // `extra` is more JSON members for the record (the map packet's "entries").
  void publish(Packet packet, double utc_ms, double met_s, std::vector<double> values, std::string extra = {});

  struct Impl;

 private:
  explicit StationServer(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

// The JSON text of one record as the page receives it: {"packet":..,"utc":..,"met":..,"<key>":value,...}; event
// records also carry "event.name". `only` limits the values to one point key (empty: all).
[[nodiscard]] std::string record_json(Packet packet, double utc_ms, double met_s, const std::vector<double>& values,
                                      const std::string& only = {}, const std::string& extra = {});

}  // namespace cairn::ground
