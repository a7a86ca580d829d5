#include "cairn/odometry/rover_samples.hpp"

#include <string_view>

namespace cairn::odometry {
namespace {

// The ICD's message and signal names, in the field order the decoder reads them.
struct MessageLayout {
  std::string_view message;
  std::array<std::string_view, 6> fields;
  std::array<std::uint8_t, 6> lengths;  // expected bit lengths (0 = field unused)
};

constexpr MessageLayout kWheelLayout{
    "WHEEL_ENCODERS",
    {"LEFT_TICKS", "RIGHT_TICKS", "LEFT_FAULT", "RIGHT_FAULT", "LEFT_STALLED", "RIGHT_STALLED"},
    {24, 24, 1, 1, 1, 1}};
constexpr MessageLayout kGyroLayout{
    "GYRO_RATES", {"GYRO_X", "GYRO_Y", "GYRO_Z", "GYRO_FAULT", "GYRO_SATURATED", "COUNTER"}, {16, 16, 16, 1, 1, 4}};
constexpr MessageLayout kAccelLayout{
    "ACCELERATION", {"ACCEL_X", "ACCEL_Y", "ACCEL_Z", "ACCEL_FAULT", "ACCEL_SATURATED", ""}, {16, 16, 16, 1, 1, 0}};
constexpr MessageLayout kVelocityLayout{"BODY_VELOCITY", {"SPEED", "YAW_RATE", "VELOCITY_VALID", "", "", ""}, {16, 16, 1, 0, 0, 0}};
constexpr MessageLayout kAckermannLayout{
    "ACKERMANN", {"SPEED", "STEERING_ANGLE", "ACKERMANN_VALID", "", "", ""}, {16, 16, 1, 0, 0, 0}};

const MessageLayout& layout_of(SampleKind kind) noexcept {
  switch (kind) {
    case SampleKind::kGyro: return kGyroLayout;
    case SampleKind::kAccel: return kAccelLayout;
    case SampleKind::kVelocity: return kVelocityLayout;
    case SampleKind::kAckermann: return kAckermannLayout;
    case SampleKind::kWheel:
    case SampleKind::kNone: break;
  }
  return kWheelLayout;
}

}  // namespace

Status RoverFrameDecoder::bind(SampleKind kind, Binding& b) noexcept {
  const MessageLayout& layout = layout_of(kind);
  b = Binding{};
  b.signal.fill(-1);
  b.message = tables_->find(layout.message);
  if (b.message == nullptr) return Status::kOk;  // an optional message this rover does not send
  for (std::size_t i = 0; i < layout.fields.size(); ++i) {
    if (layout.fields[i].empty()) continue;
    const int index = tables_->find_signal(*b.message, layout.fields[i]);
    const SignalDef* s = index < 0 ? nullptr : &tables_->signals[static_cast<std::size_t>(index)];
    if (s == nullptr || s->length != layout.lengths[i] || is_multiplexed(s->mux) || !s->decodable) {
      refused_message_ = layout.message;
      refused_signal_ = layout.fields[i];
      return Status::kConfig;
    }
    b.signal[i] = static_cast<std::int32_t>(index);
  }
  return Status::kOk;
}

Status RoverFrameDecoder::init(const DbcTables& tables, const FrameValidatorConfig& config) noexcept {
  tables_ = &tables;
  counters_ = {};
  refused_message_ = {};
  refused_signal_ = {};
  const Status v = validator_.init(tables, config);
  if (!ok(v)) {
    if (validator_.refused() != nullptr) refused_message_ = validator_.refused()->name.view();
    return v;
  }
  const std::pair<SampleKind, Binding*> all[] = {{SampleKind::kWheel, &wheel_},
                                                 {SampleKind::kGyro, &gyro_},
                                                 {SampleKind::kAccel, &accel_},
                                                 {SampleKind::kVelocity, &velocity_},
                                                 {SampleKind::kAckermann, &ackermann_}};
  for (const auto& [kind, binding] : all) {
    const Status s = bind(kind, *binding);
    if (!ok(s)) return s;
  }
  // The tick unwrapping assumes unsigned 24-bit counters (docs/can-icd.md).
  if (wheel_.message != nullptr) {
    for (int i = 0; i < 2; ++i) {
      if (tables.signals[static_cast<std::size_t>(wheel_.signal[static_cast<std::size_t>(i)])].type != ValueType::kUnsigned) {
        refused_message_ = kWheelLayout.message;
        refused_signal_ = kWheelLayout.fields[static_cast<std::size_t>(i)];
        return Status::kConfig;
      }
    }
  }
  reset();
  return Status::kOk;
}

void RoverFrameDecoder::reset() noexcept {
  validator_.reset_sequences();
  wheel_seen_ = false;
  left_total_ = 0;
  right_total_ = 0;
}

std::uint64_t RoverFrameDecoder::raw(const Binding& b, int field, const hal::CanFrame& f) const noexcept {
  const SignalDef& s = tables_->signals[static_cast<std::size_t>(b.signal[static_cast<std::size_t>(field)])];
  return extract_raw(s, std::span<const std::uint8_t>(f.data.data(), f.len));
}

double RoverFrameDecoder::value(const Binding& b, int field, const hal::CanFrame& f) const noexcept {
  const SignalDef& s = tables_->signals[static_cast<std::size_t>(b.signal[static_cast<std::size_t>(field)])];
  return raw_to_physical(s, extract_raw(s, std::span<const std::uint8_t>(f.data.data(), f.len)));
}

void RoverFrameDecoder::decode_wheel(const hal::CanFrame& f, WheelSample& s) noexcept {
  const auto left = static_cast<std::uint32_t>(raw(wheel_, 0, f));
  const auto right = static_cast<std::uint32_t>(raw(wheel_, 1, f));
  s = WheelSample{};
  s.time = f.time;
  if (wheel_seen_) {
    s.first = false;
    s.left_delta = wheel_tick_delta(last_left_raw_, left);
    s.right_delta = wheel_tick_delta(last_right_raw_, right);
    left_total_ += s.left_delta;
    right_total_ += s.right_delta;
  }
  wheel_seen_ = true;
  last_left_raw_ = left;
  last_right_raw_ = right;
  s.left_ticks = left_total_;
  s.right_ticks = right_total_;
  s.left_fault = raw(wheel_, 2, f) != 0;
  s.right_fault = raw(wheel_, 3, f) != 0;
  s.left_stalled = raw(wheel_, 4, f) != 0;
  s.right_stalled = raw(wheel_, 5, f) != 0;
}

Status RoverFrameDecoder::decode(const hal::CanFrame& frame, RoverSample& out) noexcept {
  out.kind = SampleKind::kNone;
  if (tables_ == nullptr) return Status::kNotFound;
  const MessageDef* m = nullptr;
  const FrameVerdict verdict = validator_.check(frame, &m);
  if (verdict == FrameVerdict::kUnknownId) return Status::kNotFound;
  if (verdict != FrameVerdict::kAccepted) return Status::kInvalidInput;
  if (m == wheel_.message) {
    decode_wheel(frame, out.wheel);
    out.kind = SampleKind::kWheel;
    ++counters_.wheel;
    counters_.faults += (out.wheel.left_fault || out.wheel.right_fault) ? 1U : 0U;
  } else if (m == gyro_.message) {
    GyroSample& g = out.gyro;
    g.time = frame.time;
    for (int i = 0; i < 3; ++i) g.rate[static_cast<std::size_t>(i)] = value(gyro_, i, frame);
    g.fault = raw(gyro_, 3, frame) != 0;
    g.saturated = raw(gyro_, 4, frame) != 0;
    g.sample_counter = static_cast<std::uint8_t>(raw(gyro_, 5, frame));
    out.kind = SampleKind::kGyro;
    ++counters_.gyro;
    counters_.faults += g.fault ? 1U : 0U;
  } else if (m == accel_.message) {
    AccelSample& a = out.accel;
    a.time = frame.time;
    for (int i = 0; i < 3; ++i) a.specific_force[static_cast<std::size_t>(i)] = value(accel_, i, frame);
    a.fault = raw(accel_, 3, frame) != 0;
    a.saturated = raw(accel_, 4, frame) != 0;
    out.kind = SampleKind::kAccel;
    ++counters_.accel;
    counters_.faults += a.fault ? 1U : 0U;
  } else if (m == velocity_.message) {
    VelocitySample& v = out.velocity;
    v.time = frame.time;
    v.speed = value(velocity_, 0, frame);
    v.yaw_rate = value(velocity_, 1, frame);
    v.valid = raw(velocity_, 2, frame) != 0;
    out.kind = SampleKind::kVelocity;
    ++counters_.velocity;
  } else if (m == ackermann_.message) {
    AckermannSample& a = out.ackermann;
    a.time = frame.time;
    a.speed = value(ackermann_, 0, frame);
    a.steering_angle = value(ackermann_, 1, frame);
    a.valid = raw(ackermann_, 2, frame) != 0;
    out.kind = SampleKind::kAckermann;
    ++counters_.ackermann;
  } else {
    return Status::kNotFound;  // a valid frame of a DBC message that is no sensor sample
  }
  return Status::kOk;
}

}  // namespace cairn::odometry
