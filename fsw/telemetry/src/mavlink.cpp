// MAVLink 2 payloads and framing (mavlink.hpp). The payload offsets are the wire order of the official
// definitions; tests/integration/mavlink has node-mavlink decode these bytes field by field.
#include "cairn/telemetry/mavlink.hpp"

#include <bit>

namespace cairn::telemetry::mavlink {
namespace {

// Little-endian writes at a running offset into a payload whose size the caller's span fixes.
class LittleEndianWriter {
 public:
  explicit LittleEndianWriter(std::span<std::uint8_t> out) noexcept : out_(out) {}
  void u8(std::uint8_t v) noexcept { put(v, 1); }
  void u32(std::uint32_t v) noexcept { put(v, 4); }
  void u64(std::uint64_t v) noexcept { put(v, 8); }
  void f32(float v) noexcept { put(std::bit_cast<std::uint32_t>(v), 4); }
  template <std::size_t N>
  void f32s(const std::array<float, N>& v) noexcept {
    for (const float x : v) f32(x);
  }
  [[nodiscard]] std::size_t size() const noexcept { return pos_; }

 private:
  void put(std::uint64_t v, std::size_t n) noexcept {
    for (std::size_t i = 0; i < n && pos_ < out_.size(); ++i) out_[pos_++] = static_cast<std::uint8_t>(v >> (8 * i));
  }
  std::span<std::uint8_t> out_;
  std::size_t pos_ = 0;
};

}  // namespace

void write_payload(const Heartbeat& m, std::span<std::uint8_t, kHeartbeatInfo.payload_size> out) noexcept {
  LittleEndianWriter w(out);
  w.u32(m.custom_mode);
  w.u8(m.type);
  w.u8(m.autopilot);
  w.u8(m.base_mode);
  w.u8(m.system_status);
  w.u8(m.mavlink_version);
}

void write_payload(const Odometry& m, std::span<std::uint8_t, kOdometryInfo.payload_size> out) noexcept {
  LittleEndianWriter w(out);
  w.u64(m.time_usec);
  w.f32s(m.position);
  w.f32s(m.q);
  w.f32s(m.velocity);
  w.f32s(m.angular_rate);
  w.f32s(m.pose_covariance);
  w.f32s(m.velocity_covariance);
  w.u8(m.frame_id);
  w.u8(m.child_frame_id);
  // Extensions, in XML order.
  w.u8(m.reset_counter);
  w.u8(m.estimator_type);
  w.u8(static_cast<std::uint8_t>(m.quality));
}

Result<std::size_t> FrameEncoder::frame(const MessageInfo& info, std::span<const std::uint8_t> payload,
                                        std::span<std::uint8_t> out) noexcept {
  const std::size_t length = truncated_length(payload);
  const std::size_t total = kHeaderSize + length + kChecksumSize;
  if (out.size() < total) return Status::kFull;
  out[0] = kStx;
  out[1] = static_cast<std::uint8_t>(length);
  out[2] = 0;  // incompatibility flags: unsigned
  out[3] = 0;  // compatibility flags
  out[4] = sequence_;
  out[5] = system_id_;
  out[6] = component_id_;
  out[7] = static_cast<std::uint8_t>(info.id & 0xFFu);
  out[8] = static_cast<std::uint8_t>((info.id >> 8) & 0xFFu);
  out[9] = static_cast<std::uint8_t>((info.id >> 16) & 0xFFu);
  for (std::size_t i = 0; i < length; ++i) out[kHeaderSize + i] = payload[i];
  std::uint16_t crc = crc_mcrf4xx(out.subspan(1, kHeaderSize - 1 + length));
  const std::uint8_t extra = info.crc_extra;
  crc = crc_mcrf4xx(std::span<const std::uint8_t>(&extra, 1), crc);
  out[kHeaderSize + length] = static_cast<std::uint8_t>(crc & 0xFFu);
  out[kHeaderSize + length + 1] = static_cast<std::uint8_t>(crc >> 8);
  ++sequence_;  // wraps 255 -> 0
  return total;
}

Result<std::size_t> FrameEncoder::encode(const Heartbeat& m, std::span<std::uint8_t> out) noexcept {
  std::array<std::uint8_t, kHeartbeatInfo.payload_size> payload{};
  write_payload(m, payload);
  return frame(kHeartbeatInfo, payload, out);
}

Result<std::size_t> FrameEncoder::encode(const Odometry& m, std::span<std::uint8_t> out) noexcept {
  std::array<std::uint8_t, kOdometryInfo.payload_size> payload{};
  write_payload(m, payload);
  return frame(kOdometryInfo, payload, out);
}

}  // namespace cairn::telemetry::mavlink
