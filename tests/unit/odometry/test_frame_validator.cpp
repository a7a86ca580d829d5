// Specification of the rover frame validator (docs/can-icd.md, "Integrity") over config/rover.dbc.
#include <gtest/gtest.h>

#include <array>
#include <memory>
#include <string>

#include "cairn/odometry/frame_validator.hpp"
#include "cairn/test/alloc_guard.hpp"
#include "cairn/test/shared_data.hpp"

namespace cairn::odometry {
namespace {

TEST(RoverChecksum, Crc8SaeJ1850CheckValue) {
  const std::string check = "123456789";
  const std::span<const std::uint8_t> bytes(reinterpret_cast<const std::uint8_t*>(check.data()), check.size());
  // The catalogue check value of CRC-8/SAE-J1850 (width 8, poly 0x1D, init 0xFF, xorout 0xFF).
  EXPECT_EQ(crc8_sae_j1850(bytes), 0x4B);
}

TEST(RoverChecksum, CoversTheIdAndEveryByteButItself) {
  std::array<std::uint8_t, 8> data{1, 2, 3, 4, 5, 6, 7, 0};
  const std::uint8_t c = rover_checksum(0x130, data, 7);
  // Equal to one CRC over [id lo, id hi, bytes 0..6].
  const std::array<std::uint8_t, 9> seq{0x30, 0x01, 1, 2, 3, 4, 5, 6, 7};
  EXPECT_EQ(c, crc8_sae_j1850(seq));
  data[7] = 0xAA;  // the checksum byte itself is excluded
  EXPECT_EQ(rover_checksum(0x130, data, 7), c);
  EXPECT_NE(rover_checksum(0x131, data, 7), c);  // the id is protected too
  data[3] ^= 0x10;
  EXPECT_NE(rover_checksum(0x130, data, 7), c);
}

class RoverValidator : public ::testing::Test {
 protected:
  void SetUp() override {
    DbcParseError err;
    const std::string path = (test::source_dir() / "config/rover.dbc").string();
    ASSERT_EQ(load_dbc(path.c_str(), *tables_, err), Status::kOk) << err.line << ": " << err.message.data();
    ASSERT_EQ(validator_.init(*tables_), Status::kOk);
    wheels_ = tables_->find("WHEEL_ENCODERS");
    ASSERT_NE(wheels_, nullptr);
  }

  hal::CanFrame wheel_frame(double left, double right, std::uint8_t counter) {
    const std::array<SignalValue, 2> v{{{static_cast<std::uint16_t>(tables_->find_signal(*wheels_, "LEFT_TICKS")), left},
                                        {static_cast<std::uint16_t>(tables_->find_signal(*wheels_, "RIGHT_TICKS")), right}}};
    hal::CanFrame f{};
    EXPECT_EQ(encode_frame(*tables_, *wheels_, v, f), Status::kOk);
    EXPECT_EQ(validator_.seal(f, counter), Status::kOk);
    return f;
  }

  std::unique_ptr<DbcTables> tables_ = std::make_unique<DbcTables>();
  FrameValidator validator_;
  const MessageDef* wheels_ = nullptr;
};

TEST_F(RoverValidator, SealedFramesInSequenceAreAccepted) {
  for (std::uint8_t c = 0; c < 40; ++c) {
    const hal::CanFrame f = wheel_frame(1000.0 + c, 2000.0 - c, c);
    const MessageDef* m = nullptr;
    ASSERT_EQ(validator_.check(f, &m), FrameVerdict::kAccepted) << int(c);
    EXPECT_EQ(m, wheels_);
  }
  EXPECT_EQ(validator_.counters().accepted, 40U);
  EXPECT_EQ(validator_.counters().frames_lost, 0U);
}

TEST_F(RoverValidator, UnknownIdsAreIgnoredAndCounted) {
  hal::CanFrame f = wheel_frame(1, 2, 0);
  f.id = 0x7AB;
  EXPECT_EQ(validator_.check(f), FrameVerdict::kUnknownId);
  f.id = wheels_->id;
  f.flags = hal::can_flags::kExtended;  // same number, other id space
  EXPECT_EQ(validator_.check(f), FrameVerdict::kUnknownId);
  EXPECT_EQ(validator_.counters().unknown_id, 2U);
  EXPECT_EQ(validator_.counters().accepted, 0U);
}

TEST_F(RoverValidator, WrongLengthIsRejectedAndCounted) {
  hal::CanFrame f = wheel_frame(1, 2, 0);
  f.len = 7;
  EXPECT_EQ(validator_.check(f), FrameVerdict::kWrongLength);
  f.len = 0;
  EXPECT_EQ(validator_.check(f), FrameVerdict::kWrongLength);
  EXPECT_EQ(validator_.counters().wrong_length, 2U);
}

TEST_F(RoverValidator, BadChecksumIsRejectedAndCounted) {
  hal::CanFrame f = wheel_frame(1, 2, 0);
  f.data[2] ^= 0x01;  // a single flipped bit
  EXPECT_EQ(validator_.check(f), FrameVerdict::kBadChecksum);
  f = wheel_frame(1, 2, 0);
  f.data[7] ^= 0x80;
  EXPECT_EQ(validator_.check(f), FrameVerdict::kBadChecksum);
  EXPECT_EQ(validator_.counters().bad_checksum, 2U);
  // A corrupted frame does not advance the sequence: the intact frame with the same counter is accepted.
  EXPECT_EQ(validator_.check(wheel_frame(1, 2, 0)), FrameVerdict::kAccepted);
}

TEST_F(RoverValidator, RepeatedCounterIsRejectedAsStale) {
  EXPECT_EQ(validator_.check(wheel_frame(1, 2, 5)), FrameVerdict::kAccepted);
  EXPECT_EQ(validator_.check(wheel_frame(3, 4, 5)), FrameVerdict::kRepeatedCounter);
  EXPECT_EQ(validator_.check(wheel_frame(3, 4, 6)), FrameVerdict::kAccepted);
  EXPECT_EQ(validator_.counters().repeated_counter, 1U);
}

TEST_F(RoverValidator, CounterGapsAreCountedAndLargeJumpsRejectedThenResynchronised) {
  EXPECT_EQ(validator_.check(wheel_frame(0, 0, 14)), FrameVerdict::kAccepted);
  EXPECT_EQ(validator_.check(wheel_frame(0, 0, 1)), FrameVerdict::kAccepted);  // 15, 0 lost (wraps)
  EXPECT_EQ(validator_.counters().frames_lost, 2U);
  EXPECT_EQ(validator_.check(wheel_frame(0, 0, 10)), FrameVerdict::kCounterJump);  // +9 > 7
  EXPECT_EQ(validator_.check(wheel_frame(0, 0, 11)), FrameVerdict::kAccepted);
  EXPECT_EQ(validator_.counters().counter_jumps, 1U);
  validator_.reset_sequences();
  EXPECT_EQ(validator_.check(wheel_frame(0, 0, 11)), FrameVerdict::kAccepted);  // a fresh start
}

TEST_F(RoverValidator, SequencesArePerMessage) {
  const MessageDef* gyro = tables_->find("GYRO_RATES");
  ASSERT_NE(gyro, nullptr);
  hal::CanFrame g{};
  ASSERT_EQ(encode_frame(*tables_, *gyro, {}, g), Status::kOk);
  ASSERT_EQ(validator_.seal(g, 3), Status::kOk);
  EXPECT_EQ(validator_.check(wheel_frame(0, 0, 3)), FrameVerdict::kAccepted);
  EXPECT_EQ(validator_.check(g), FrameVerdict::kAccepted);  // same counter value, other message
}

TEST_F(RoverValidator, RemoteAndErrorFramesAreNotData) {
  hal::CanFrame f = wheel_frame(1, 2, 0);
  f.flags = hal::can_flags::kRemote;
  EXPECT_EQ(validator_.check(f), FrameVerdict::kNotData);
  f.flags = hal::can_flags::kError;
  EXPECT_EQ(validator_.check(f), FrameVerdict::kNotData);
  EXPECT_EQ(validator_.counters().not_data, 2U);
}

TEST_F(RoverValidator, CheckTouchesNoHeap) {
  std::array<hal::CanFrame, 16> frames{};
  for (std::uint8_t c = 0; c < 16; ++c) frames[c] = wheel_frame(c * 10.0, c * 20.0, c);
  std::size_t accepted = 0;
  EXPECT_NO_HEAP({
    for (int round = 0; round < 50; ++round) {
      for (const hal::CanFrame& f : frames) accepted += validator_.check(f) == FrameVerdict::kAccepted ? 1 : 0;
    }
  });
  EXPECT_EQ(accepted, 16U * 50U);
}

TEST(FrameValidatorInit, UnprotectedMessagesAreAConfigurationErrorWhenProtectionIsRequired) {
  auto tables = std::make_unique<DbcTables>();
  DbcParseError err;
  ASSERT_EQ(parse_dbc("BO_ 1 A: 8 ECU\n SG_ COUNTER : 52|4@1+ (1,0) [0|15] \"\" X\n", *tables, err), Status::kOk);
  FrameValidator v;
  EXPECT_EQ(v.init(*tables), Status::kConfig);
  FrameValidatorConfig lenient;
  lenient.require_protection = false;
  EXPECT_EQ(v.init(*tables, lenient), Status::kOk);
  ASSERT_EQ(parse_dbc("BO_ 1 A: 8 ECU\n SG_ COUNTER : 52|4@1+ (1,0) [0|15] \"\" X\n"
                      " SG_ CHECKSUM : 57|8@1+ (1,0) [0|15] \"\" X\n",
                      *tables, err),
            Status::kOk);
  EXPECT_EQ(v.init(*tables), Status::kConfig);  // 57|8 does not fit 8 bytes: kept, never decoded, so no checksum
  ASSERT_NE(v.refused(), nullptr);
  EXPECT_EQ(v.refused()->name, "A");
  ASSERT_EQ(parse_dbc("BO_ 1 A: 8 ECU\n SG_ COUNTER : 52|4@1+ (1,0) [0|15] \"\" X\n"
                      " SG_ CHECKSUM : 4|8@1+ (1,0) [0|15] \"\" X\n",
                      *tables, err),
            Status::kOk);
  EXPECT_EQ(v.init(*tables), Status::kConfig);  // not byte-aligned
}

}  // namespace
}  // namespace cairn::odometry
