// CCSDS primary header, CUC time, sequence counting (requirements TLM-01..03).
#include <gtest/gtest.h>

#include <array>
#include <cstdint>

#include "cairn/telemetry/decoder.hpp"
#include "cairn/telemetry/encoder.hpp"
#include "cairn/telemetry/space_packet.hpp"

namespace cairn::telemetry {
namespace {

TEST(PrimaryHeader, FieldsLandOnTheirCcsdsBits) {
  PrimaryHeader h;
  h.apid = 0x5A3;
  h.sequence_count = 0x2BCD;
  h.data_length = 0xA1B2;
  std::array<std::uint8_t, 6> out{};
  ASSERT_EQ(encode_primary_header(h, out), Status::kOk);
  // 000 | 0 | 1 | 101 1010 0011  -> 0x0DA3;  11 | 10 1011 1100 1101 -> 0xEBCD
  EXPECT_EQ(out, (std::array<std::uint8_t, 6>{0x0D, 0xA3, 0xEB, 0xCD, 0xA1, 0xB2}));
  PrimaryHeader back;
  ASSERT_EQ(decode_primary_header(out, back), Status::kOk);
  EXPECT_EQ(back.version, 0);
  EXPECT_EQ(back.type, 0);
  EXPECT_TRUE(back.secondary_header);
  EXPECT_EQ(back.apid, 0x5A3);
  EXPECT_EQ(back.sequence_flags, 0b11);
  EXPECT_EQ(back.sequence_count, 0x2BCD);
  EXPECT_EQ(back.data_length, 0xA1B2);
}

TEST(PrimaryHeader, RejectsFieldsWiderThanTheirBits) {
  std::array<std::uint8_t, 6> out{};
  PrimaryHeader h;
  h.apid = 0x800;
  EXPECT_EQ(encode_primary_header(h, out), Status::kOutOfRange);
  h.apid = 1;
  h.sequence_count = 16384;
  EXPECT_EQ(encode_primary_header(h, out), Status::kOutOfRange);
  h.sequence_count = 0;
  std::array<std::uint8_t, 5> small{};
  EXPECT_EQ(encode_primary_header(h, small), Status::kFull);
}

TEST(CucTime, SplitsSecondsAndBinaryFractions) {
  const Result<CucTime> c = to_cuc(Timestamp::from_ns(1'500'000'000));
  ASSERT_TRUE(c.ok());
  EXPECT_EQ(c.value().coarse, 1u);
  EXPECT_EQ(c.value().fine, 0x800000u);
  // Nearest fine tick (59.6 ns): 3.99999996 s is the last tick of second 3; 3.999999999 s rounds into second 4.
  const Result<CucTime> d = to_cuc(Timestamp::from_ns(3'999'999'960));
  ASSERT_TRUE(d.ok());
  EXPECT_EQ(d.value().coarse, 3u);
  EXPECT_EQ(d.value().fine, 0xFFFFFFu);
  const Result<CucTime> e = to_cuc(Timestamp::from_ns(3'999'999'999));
  ASSERT_TRUE(e.ok());
  EXPECT_EQ(e.value().coarse, 4u);
  EXPECT_EQ(e.value().fine, 0u);
}

TEST(CucTime, RoundTripsWithinOneFineTick) {
  constexpr std::uint64_t kRange = (1ULL << 32) * 1'000'000'000ULL;  // every representable nanosecond
  std::uint64_t x = 0x243F6A8885A308D3ULL;
  for (int i = 0; i < 2000; ++i) {
    x = x * 6364136223846793005ULL + 1442695040888963407ULL;  // Knuth MMIX LCG
    const auto ns = static_cast<std::int64_t>(i < 1000 ? (x >> 11) % kRange : (x >> 11) % 5'000'000'000ULL);
    const Result<CucTime> c = to_cuc(Timestamp::from_ns(ns));
    ASSERT_TRUE(c.ok()) << ns;
    ASSERT_LT(c.value().fine, 1u << 24);
    const std::int64_t error = from_cuc(c.value()).ns - ns;
    // Rounding to the nearest 2^-24 s, then to the nearest ns: |error| <= 29.8 + 0.5 ns.
    EXPECT_LE(error, 30) << ns;
    EXPECT_GE(error, -30) << ns;
    // A decoded time encodes back to the same tick, so re-sending a packet does not move its time.
    const Result<CucTime> again = to_cuc(from_cuc(c.value()));
    ASSERT_TRUE(again.ok());
    EXPECT_EQ(again.value().coarse, c.value().coarse) << ns;
    EXPECT_EQ(again.value().fine, c.value().fine) << ns;
  }
}

TEST(CucTime, RejectsTimesItCannotRepresent) {
  EXPECT_EQ(to_cuc(Timestamp::from_ns(-1)).status(), Status::kOutOfRange);
  EXPECT_EQ(to_cuc(Timestamp::invalid()).status(), Status::kOutOfRange);
  EXPECT_EQ(to_cuc(Timestamp::from_ns((1LL << 32) * 1'000'000'000)).status(), Status::kOutOfRange);
  // The last tick of the last second; a time closer to 2^32 s than half a tick rounds past the range.
  EXPECT_TRUE(to_cuc(Timestamp::from_ns((1LL << 32) * 1'000'000'000 - 30)).ok());
  EXPECT_EQ(to_cuc(Timestamp::from_ns((1LL << 32) * 1'000'000'000 - 1)).status(), Status::kOutOfRange);
}

TEST(SequenceCount, WrapsFrom16383ToZeroPerApid) {
  PacketEncoder encoder;
  encoder.set_next_sequence(Apid::kPose, 16382);
  std::array<std::uint8_t, kMaxPacketSize> buffer{};
  std::array<std::uint16_t, 3> seen{};
  PoseTelemetry pose;
  pose.time = Timestamp::from_ns(1);
  for (auto& s : seen) {
    ASSERT_TRUE(encoder.encode(pose, buffer).ok());
    PrimaryHeader h;
    ASSERT_EQ(decode_primary_header(buffer, h), Status::kOk);
    s = h.sequence_count;
  }
  EXPECT_EQ(seen, (std::array<std::uint16_t, 3>{16382, 16383, 0}));
  // Other APIDs keep their own counts.
  EXPECT_EQ(encoder.next_sequence(Apid::kHealth), 0);
  Event e;
  ASSERT_TRUE(encoder.encode(e, buffer).ok());
  EXPECT_EQ(encoder.next_sequence(Apid::kEvents), 1);
  EXPECT_EQ(encoder.next_sequence(Apid::kPose), 1);
}

TEST(SequenceCount, AFailedEncodeDoesNotConsumeACount) {
  PacketEncoder encoder;
  std::array<std::uint8_t, kPosePacketSize - 1> too_small{};
  PoseTelemetry pose;
  EXPECT_EQ(encoder.encode(pose, too_small).status(), Status::kFull);
  pose.time = Timestamp::from_ns(-5);
  std::array<std::uint8_t, kPosePacketSize> buffer{};
  EXPECT_EQ(encoder.encode(pose, buffer).status(), Status::kOutOfRange);
  EXPECT_EQ(encoder.next_sequence(Apid::kPose), 0);
}

}  // namespace
}  // namespace cairn::telemetry
