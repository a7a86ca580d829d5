// The map packet (APID 0x104, docs/telemetry-icd.md §6b): layout, round trip, and the decoder's field checks.
#include <gtest/gtest.h>

#include <array>
#include <bit>
#include <cstdint>
#include <cstdlib>
#include <cstring>

#include "cairn/telemetry/crc16.hpp"
#include "cairn/telemetry/decoder.hpp"
#include "cairn/telemetry/encoder.hpp"
#include "cairn/test/alloc_guard.hpp"

namespace cairn::telemetry {
namespace {

using Buffer = std::array<std::uint8_t, kMaxPacketSize>;

std::uint64_t be(const Buffer& b, std::size_t offset, std::size_t n) {
  std::uint64_t v = 0;
  for (std::size_t i = 0; i < n; ++i) v = (v << 8) | b[offset + i];
  return v;
}
float f32_at(const Buffer& b, std::size_t offset) {
  return std::bit_cast<float>(static_cast<std::uint32_t>(be(b, offset, 4)));
}

MapTelemetry sample_map() {
  MapTelemetry m;
  m.time = Timestamp::from_seconds(42.5);
  m.snapshot = 0x01020304;
  m.chunk = 2;
  m.chunk_count = 3;
  m.landmarks = 53;
  m.entry_count = 5;
  for (std::uint8_t i = 0; i < m.entry_count; ++i) {
    m.entries[i].id = 1000u + i;
    m.entries[i].type = static_cast<MapLandmarkType>(i % 3);
    m.entries[i].position = {1.5f * i, -2.25f * i, 0.125f};
  }
  return m;
}

void reseal(Buffer& b, std::size_t n) {
  const std::uint16_t crc = crc16_ccitt_false(std::span(b).first(n - 2));
  b[n - 2] = static_cast<std::uint8_t>(crc >> 8);
  b[n - 1] = static_cast<std::uint8_t>(crc);
}

TEST(MapPacket, FieldsSitAtTheirIcdOffsets) {
  PacketEncoder encoder;
  Buffer b{};
  const auto n = encoder.encode(sample_map(), b);
  ASSERT_TRUE(n.ok());
  EXPECT_EQ(n.value(), 436u);
  EXPECT_EQ(n.value(), kMapPacketSize);
  EXPECT_EQ(be(b, 0, 2) & 0x7FF, 0x104u);
  EXPECT_EQ(be(b, 4, 2), 436u - 7);
  EXPECT_EQ(be(b, 14, 4), 0x01020304u);
  EXPECT_EQ(be(b, 18, 2), 2u);
  EXPECT_EQ(be(b, 20, 2), 3u);
  EXPECT_EQ(be(b, 22, 2), 53u);
  EXPECT_EQ(be(b, 24, 1), 5u);
  EXPECT_EQ(be(b, 25, 1), 0u);
  for (std::size_t i = 0; i < 5; ++i) {
    const std::size_t at = 26 + 17 * i;
    EXPECT_EQ(be(b, at, 4), 1000u + i);
    EXPECT_EQ(be(b, at + 4, 1), i % 3);
    EXPECT_EQ(f32_at(b, at + 5), 1.5f * static_cast<float>(i));
    EXPECT_EQ(f32_at(b, at + 9), -2.25f * static_cast<float>(i));
    EXPECT_EQ(f32_at(b, at + 13), 0.125f);
  }
  for (std::size_t at = 26 + 17 * 5; at < 434; ++at) EXPECT_EQ(b[at], 0) << at;  // unused entries are zeros
}

TEST(MapPacket, EncodeThenDecodeReturnsEveryField) {
  PacketEncoder encoder;
  Buffer b{};
  const MapTelemetry m = sample_map();
  const auto n = encoder.encode(m, b);
  ASSERT_TRUE(n.ok());
  DecodedPacket d;
  DecodeError why{};
  ASSERT_EQ(decode_packet(std::span(b).first(n.value()), d, why), Status::kOk) << to_string(why);
  EXPECT_EQ(d.apid, Apid::kMap);
  EXPECT_EQ(d.map.snapshot, m.snapshot);
  EXPECT_EQ(d.map.chunk, m.chunk);
  EXPECT_EQ(d.map.chunk_count, m.chunk_count);
  EXPECT_EQ(d.map.landmarks, m.landmarks);
  ASSERT_EQ(d.map.entry_count, m.entry_count);
  for (std::size_t i = 0; i < m.entry_count; ++i) {
    EXPECT_EQ(d.map.entries[i].id, m.entries[i].id);
    EXPECT_EQ(d.map.entries[i].type, m.entries[i].type);
    EXPECT_EQ(d.map.entries[i].position, m.entries[i].position);
  }
  EXPECT_LE(std::llabs(d.map.time.ns - m.time.ns), 30);
  EXPECT_EQ(encoder.next_sequence(Apid::kMap), 1);
}

TEST(MapPacket, TheEncoderRefusesAChunkBeyondItsCountOrTooManyEntries) {
  PacketEncoder encoder;
  Buffer b{};
  MapTelemetry m = sample_map();
  m.chunk = 3;
  EXPECT_EQ(encoder.encode(m, b).status(), Status::kInvalidInput);
  m = sample_map();
  m.entry_count = kMapEntriesPerChunk + 1;
  EXPECT_EQ(encoder.encode(m, b).status(), Status::kInvalidInput);
  EXPECT_EQ(encoder.next_sequence(Apid::kMap), 0);  // failed encodes consume no count
}

TEST(MapPacket, TheDecoderRefusesOutOfRangeFieldsAndNonZeroUnusedEntries) {
  PacketEncoder encoder;
  Buffer good{};
  const std::size_t n = encoder.encode(sample_map(), good).value();
  const auto refused = [n](Buffer b, std::size_t offset, std::uint8_t value) {
    b[offset] = value;
    reseal(b, n);
    DecodedPacket d;
    DecodeError why{};
    const Status s = decode_packet(std::span(b).first(n), d, why);
    return s == Status::kInvalidInput && why == DecodeError::kBadField;
  };
  EXPECT_TRUE(refused(good, 19, 3));           // chunk 3 of 3
  EXPECT_TRUE(refused(good, 21, 0));           // chunk count 0
  EXPECT_TRUE(refused(good, 24, 25));          // 25 entries
  EXPECT_TRUE(refused(good, 25, 1));           // spare not zero
  EXPECT_TRUE(refused(good, 26 + 4, 3));       // type 3
  EXPECT_TRUE(refused(good, 26 + 17 * 6, 1));  // an unused entry with an id
  EXPECT_TRUE(refused(good, 433, 0x80));       // an unused entry's -0.0
  EXPECT_FALSE(refused(good, 26 + 5, 0x41));   // a used entry's position may be anything
}

TEST(MapPacket, EncodingAndDecodingDoNotTouchTheHeap) {
  if (!cairn::test::alloc_guard_active()) GTEST_SKIP() << "allocation guard not active in this build";
  PacketEncoder encoder;
  Buffer b{};
  const MapTelemetry m = sample_map();
  DecodedPacket d;
  DecodeError why{};
  std::size_t decoded = 0;
  EXPECT_NO_HEAP(for (int i = 0; i < 100; ++i) {
    const std::size_t n = encoder.encode(m, b).value_or(0);
    if (ok(decode_packet(std::span(b).first(n), d, why))) ++decoded;
  });
  EXPECT_EQ(decoded, 100u);
}

}  // namespace
}  // namespace cairn::telemetry
