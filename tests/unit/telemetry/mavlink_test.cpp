// MAVLink 2 framing (fsw/telemetry mavlink.hpp) and cairn's frames in MAVLink's (mavlink_odometry.hpp). The
// expected frames were serialised by node-mavlink 2.3.0 (MavLinkProtocolV2.serialize) from the same values.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <numbers>
#include <string>
#include <string_view>
#include <vector>

#include "cairn/telemetry/mavlink.hpp"
#include "cairn/telemetry/mavlink_odometry.hpp"
#include "cairn/test/alloc_guard.hpp"

namespace cairn::telemetry::mavlink {
namespace {

std::vector<std::uint8_t> from_hex(std::string_view hex) {
  std::vector<std::uint8_t> out;
  for (std::size_t i = 0; i + 1 < hex.size(); i += 2) {
    out.push_back(static_cast<std::uint8_t>(std::stoi(std::string(hex.substr(i, 2)), nullptr, 16)));
  }
  return out;
}

float f32_at(std::span<const std::uint8_t> b, std::size_t at) {
  float v;
  std::memcpy(&v, b.data() + at, 4);  // the host is little-endian like the wire (x86-64, aarch64)
  return v;
}

Heartbeat sample_heartbeat() {
  Heartbeat h;
  h.custom_mode = 0x04030201;
  h.system_status = kMavStateActive;
  return h;
}

Odometry sample_odometry() {
  Odometry o;
  o.time_usec = 123456789;
  o.position = {1.5F, -2.0F, 0.25F};
  o.q = {1.0F, 0.0F, 0.0F, 0.0F};
  o.velocity = {0.5F, 0.0F, 0.0F};
  o.angular_rate = {0.0F, 0.0F, -0.125F};
  o.pose_covariance[0] = 0.01F;
  o.velocity_covariance[0] = std::numeric_limits<float>::quiet_NaN();
  o.reset_counter = 2;
  o.estimator_type = kMavEstimatorTypeVio;
  o.quality = 100;
  return o;
}

TEST(Crc16Mcrf4xx, CheckValueOf123456789Is0x6F91) {
  const std::string_view check = "123456789";
  EXPECT_EQ(crc_mcrf4xx(std::span(reinterpret_cast<const std::uint8_t*>(check.data()), check.size())), 0x6F91);
  static_assert(crc_mcrf4xx(std::span<const std::uint8_t>()) == kCrcInit);
}

TEST(MavlinkFrame, AHeartbeatIsTheFrameNodeMavlinkSerialises) {
  FrameEncoder encoder(1, kMavCompIdVisualInertialOdometry);
  std::array<std::uint8_t, kMaxFrameSize> out{};
  const Result<std::size_t> n = encoder.encode(sample_heartbeat(), out);
  ASSERT_TRUE(n.ok());
  EXPECT_EQ(std::vector<std::uint8_t>(out.begin(), out.begin() + static_cast<std::ptrdiff_t>(n.value())),
            from_hex("fd0900000001c500000001020304120800040365b6"));
}

TEST(MavlinkFrame, AnOdometryFrameIsTheFrameNodeMavlinkSerialises) {
  FrameEncoder encoder(1, kMavCompIdVisualInertialOdometry);
  std::array<std::uint8_t, kMaxFrameSize> out{};
  for (int i = 0; i < 7; ++i) ASSERT_TRUE(encoder.encode(sample_heartbeat(), out).ok());  // sequence 7 next
  const Result<std::size_t> n = encoder.encode(sample_odometry(), out);
  ASSERT_TRUE(n.ok());
  const std::vector<std::uint8_t> expected = from_hex(
      "fde900000701c54b010015cd5b07000000000000c03f000000c00000803e0000803f000000000000000000000000000000"
      "3f00000000000000000000000000000000000000be0ad7233c000000000000000000000000000000000000000000000000"
      "00000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000"
      "000000000000000000c07f0000000000000000000000000000000000000000000000000000000000000000000000000000"
      "000000000000000000000000000000000000000000000000000000000000000000000000000000000000140c020364033f");
  EXPECT_EQ(std::vector<std::uint8_t>(out.begin(), out.begin() + static_cast<std::ptrdiff_t>(n.value())), expected);
}

TEST(MavlinkFrame, OdometryFieldsSitAtTheOffsetsOfTheOfficialWireOrder) {
  Odometry o = sample_odometry();
  o.q = {0.5F, 0.25F, 0.125F, 0.0625F};
  o.velocity = {3.0F, 4.0F, 5.0F};
  o.angular_rate = {6.0F, 7.0F, 8.0F};
  o.pose_covariance[20] = 9.0F;
  o.velocity_covariance[20] = 10.0F;
  o.quality = -1;
  std::array<std::uint8_t, kOdometryInfo.payload_size> p{};
  write_payload(o, p);
  EXPECT_EQ(f32_at(p, 8), 1.5F);    // x, after time_usec (u64)
  EXPECT_EQ(f32_at(p, 20), 0.5F);   // q[0]
  EXPECT_EQ(f32_at(p, 32), 0.0625F);
  EXPECT_EQ(f32_at(p, 36), 3.0F);   // vx
  EXPECT_EQ(f32_at(p, 48), 6.0F);   // rollspeed
  EXPECT_EQ(f32_at(p, 56), 8.0F);   // yawspeed
  EXPECT_EQ(f32_at(p, 60), 0.01F);  // pose_covariance[0]
  EXPECT_EQ(f32_at(p, 140), 9.0F);  // pose_covariance[20]
  EXPECT_TRUE(std::isnan(f32_at(p, 144)));  // velocity_covariance[0]
  EXPECT_EQ(f32_at(p, 224), 10.0F);
  EXPECT_EQ(p[228], kMavFrameLocalFrd);
  EXPECT_EQ(p[229], kMavFrameBodyFrd);
  EXPECT_EQ(p[230], 2);             // extensions: reset_counter, estimator_type, quality
  EXPECT_EQ(p[231], kMavEstimatorTypeVio);
  EXPECT_EQ(p[232], 0xFF);          // -1
}

TEST(MavlinkFrame, TrailingZeroBytesOfThePayloadAreCutAndTheLengthSaysSo) {
  FrameEncoder encoder(1, 1);
  std::array<std::uint8_t, kMaxFrameSize> out{};
  Odometry o = sample_odometry();
  o.reset_counter = 0;
  o.estimator_type = 0;
  o.quality = 0;  // the three extensions are zero: the payload ends at child_frame_id (offset 229)
  Result<std::size_t> n = encoder.encode(o, out);
  ASSERT_TRUE(n.ok());
  EXPECT_EQ(out[1], 230);
  EXPECT_EQ(n.value(), kHeaderSize + 230 + kChecksumSize);
  // The CRC covers only what is sent (header after STX, the truncated payload), then CRC_EXTRA.
  std::uint16_t crc = crc_mcrf4xx(std::span<const std::uint8_t>(out.data() + 1, kHeaderSize - 1 + 230));
  const std::uint8_t extra = kOdometryInfo.crc_extra;
  crc = crc_mcrf4xx(std::span<const std::uint8_t>(&extra, 1), crc);
  EXPECT_EQ(out[kHeaderSize + 230], crc & 0xFF);
  EXPECT_EQ(out[kHeaderSize + 231], crc >> 8);

  Heartbeat zero;
  zero.type = 0;
  zero.autopilot = 0;
  zero.system_status = 0;
  zero.mavlink_version = 0;
  n = encoder.encode(zero, out);
  ASSERT_TRUE(n.ok());
  EXPECT_EQ(out[1], 1) << "an all-zero payload keeps one byte";
}

TEST(MavlinkFrame, TheSequenceWrapsAndAFrameThatDoesNotFitConsumesNone) {
  FrameEncoder encoder(7, 9);
  std::array<std::uint8_t, kMaxFrameSize> out{};
  std::array<std::uint8_t, 20> small{};
  EXPECT_EQ(encoder.encode(sample_odometry(), small).status(), Status::kFull);
  EXPECT_EQ(encoder.next_sequence(), 0);
  for (int i = 0; i < 256; ++i) {
    ASSERT_TRUE(encoder.encode(sample_heartbeat(), out).ok());
    EXPECT_EQ(out[4], static_cast<std::uint8_t>(i));
    EXPECT_EQ(out[5], 7);
    EXPECT_EQ(out[6], 9);
  }
  EXPECT_EQ(encoder.next_sequence(), 0);
}

TEST(MavlinkFrame, EncodingTouchesNoHeap) {
  if (!cairn::test::alloc_guard_active()) GTEST_SKIP() << "allocation guard not active in this build";
  FrameEncoder encoder(1, 1);
  std::array<std::uint8_t, kMaxFrameSize> out{};
  const Odometry o = sample_odometry();
  const Heartbeat h = sample_heartbeat();
  CairnMotion m;
  m.covariance.setIdentity();
  std::size_t total = 0;
  EXPECT_NO_HEAP(for (int i = 0; i < 100; ++i) {
    total += encoder.encode(o, out).value_or(0);
    total += encoder.encode(h, out).value_or(0);
    total += to_odometry(m).time_usec;
  });
  EXPECT_EQ(total, 100u * (kHeaderSize + 233 + kChecksumSize + kHeaderSize + 9 + kChecksumSize));
}

// ---- frames -------------------------------------------------------------------------------------------------

// A rover at (1, 2, 3) in cairn's world, turned 90° left (yaw +π/2 about z-up), driving forward at 0.5 m/s and
// turning left at 0.1 rad/s.
CairnMotion turned_left() {
  CairnMotion m;
  m.time = Timestamp::from_ns(2'500'000'999);
  m.eta_world_body.t = Eigen::Vector3d(1.0, 2.0, 3.0);
  const double h = std::numbers::pi / 4.0;
  m.eta_world_body.q = Eigen::Vector4d(std::cos(h), 0.0, 0.0, std::sin(h));
  m.velocity_world = Eigen::Vector3d(0.0, 0.5, 0.0);          // forward = world +y after the turn
  m.angular_velocity_world = Eigen::Vector3d(0.0, 0.0, 0.1);  // left turn about z-up
  return m;
}

TEST(MavlinkOdometry, CairnsFluFramesBecomeLocalFrdAndBodyFrd) {
  const Odometry o = to_odometry(turned_left());
  EXPECT_EQ(o.time_usec, 2'500'000u);
  EXPECT_EQ(o.frame_id, kMavFrameLocalFrd);
  EXPECT_EQ(o.child_frame_id, kMavFrameBodyFrd);
  EXPECT_EQ(o.position, (std::array<float, 3>{1.0F, -2.0F, -3.0F}));
  // Left about z-up is right about z-down: yaw −90° in FRD.
  const float c = static_cast<float>(std::cos(std::numbers::pi / 4.0));
  EXPECT_NEAR(o.q[0], c, 1e-7);
  EXPECT_NEAR(o.q[1], 0.0F, 1e-7);
  EXPECT_NEAR(o.q[2], 0.0F, 1e-7);
  EXPECT_NEAR(o.q[3], -c, 1e-7);
  // Velocity and rates in the body: forward, and a yaw rate about z-down of −0.1.
  EXPECT_NEAR(o.velocity[0], 0.5F, 1e-7);
  EXPECT_NEAR(o.velocity[1], 0.0F, 1e-7);
  EXPECT_NEAR(o.velocity[2], 0.0F, 1e-7);
  EXPECT_NEAR(o.angular_rate[0], 0.0F, 1e-7);
  EXPECT_NEAR(o.angular_rate[1], 0.0F, 1e-7);
  EXPECT_NEAR(o.angular_rate[2], -0.1F, 1e-7);
}

TEST(MavlinkOdometry, ThePoseCovarianceFlipsTheSignsOfTheYAndZAxes) {
  CairnMotion m = turned_left();
  using namespace motion;
  m.covariance(kPosition + 0, kPosition + 0) = 1.0;
  m.covariance(kPosition + 1, kPosition + 1) = 4.0;
  m.covariance(kPosition + 2, kPosition + 2) = 9.0;
  m.covariance(kPosition + 0, kPosition + 1) = m.covariance(kPosition + 1, kPosition + 0) = 0.5;
  m.covariance(kPosition + 1, kPosition + 2) = m.covariance(kPosition + 2, kPosition + 1) = 0.25;
  m.covariance(kAttitude + 2, kAttitude + 2) = 0.01;                                     // yaw
  m.covariance(kPosition + 0, kAttitude + 2) = m.covariance(kAttitude + 2, kPosition + 0) = 0.03;
  const Odometry o = to_odometry(m);
  EXPECT_FLOAT_EQ(o.pose_covariance[0], 1.0F);    // (x, x)
  EXPECT_FLOAT_EQ(o.pose_covariance[1], -0.5F);   // (x, y): y flips
  EXPECT_FLOAT_EQ(o.pose_covariance[6], 4.0F);    // (y, y)
  EXPECT_FLOAT_EQ(o.pose_covariance[7], 0.25F);   // (y, z): both flip
  EXPECT_FLOAT_EQ(o.pose_covariance[11], 9.0F);   // (z, z)
  EXPECT_FLOAT_EQ(o.pose_covariance[5], -0.03F);  // (x, yaw): yaw about z-down flips
  EXPECT_FLOAT_EQ(o.pose_covariance[20], 0.01F);  // (yaw, yaw)
}

TEST(MavlinkOdometry, TheVelocityCovarianceIsInTheBodyAndTakesTheAttitudeUncertainty) {
  CairnMotion m = turned_left();
  using namespace motion;
  // World-frame velocity variances: x 1, y 4. After the 90° turn the body's forward axis is world y.
  m.covariance(kVelocity + 0, kVelocity + 0) = 1.0;
  m.covariance(kVelocity + 1, kVelocity + 1) = 4.0;
  Odometry o = to_odometry(m);
  EXPECT_FLOAT_EQ(o.velocity_covariance[0], 4.0F);  // (vx, vx): forward
  EXPECT_FLOAT_EQ(o.velocity_covariance[6], 1.0F);  // (vy, vy): right
  // A yaw uncertainty turns the 0.5 m/s forward velocity sideways: σ_vy² = (0.5 σ_yaw)².
  m.covariance.setZero();
  m.covariance(kAttitude + 2, kAttitude + 2) = 0.04;
  o = to_odometry(m);
  EXPECT_NEAR(o.velocity_covariance[0], 0.0F, 1e-9);
  EXPECT_NEAR(o.velocity_covariance[6], 0.25 * 0.04, 1e-8);
}

TEST(MavlinkOdometry, ANonFiniteCovarianceIsSentAsUnknownWithNanFirst) {
  CairnMotion m = turned_left();
  m.covariance.setIdentity();
  m.covariance(motion::kVelocity, motion::kVelocity) = std::numeric_limits<double>::infinity();
  const Odometry o = to_odometry(m);
  EXPECT_FALSE(std::isnan(o.pose_covariance[0]));
  EXPECT_EQ(o.pose_covariance[0], 1.0F);
  EXPECT_TRUE(std::isnan(o.velocity_covariance[0]));
}

}  // namespace
}  // namespace cairn::telemetry::mavlink
