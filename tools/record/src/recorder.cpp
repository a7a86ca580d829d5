#include "cairn/record/recorder.hpp"

#include <cerrno>
#include <cinttypes>
#include <cstring>
#include <span>
#include <system_error>

#include "cairn/candump/candump.hpp"
#include "cairn/replay/pgm.hpp"
#include "cairn/replay/recording.hpp"

namespace cairn::record {
namespace fs = std::filesystem;

Recorder::~Recorder() {
  if (can_log_ != nullptr) std::fclose(can_log_);
  if (frames_csv_ != nullptr) std::fclose(frames_csv_);
}

Status Recorder::open(const RecorderOptions& options, hal::CanBus* can, hal::Camera* camera) {
  options_ = options;
  can_ = can;
  camera_ = camera;
  counters_ = {};
  last_frame_ns_ = -1;
  std::error_code ec;
  if (fs::exists(options_.out, ec) && !fs::is_empty(options_.out, ec)) {
    last_error_ = options_.out.string() + ": exists and is not empty (a recording is never overwritten)";
    return Status::kConfig;
  }
  fs::create_directories(options_.out, ec);
  if (ec) {
    last_error_ = options_.out.string() + ": cannot create: " + ec.message();
    return Status::kIoError;
  }
  if (can_ != nullptr) {
    const fs::path log = options_.out / replay::kCanLog;
    can_log_ = std::fopen(log.c_str(), "w");
    if (can_log_ == nullptr) {
      last_error_ = log.string() + ": " + std::strerror(errno);
      return Status::kIoError;
    }
    batch_.assign(options_.can_batch == 0 ? 1 : options_.can_batch, hal::CanFrame{});
    options_.description.can_log = replay::kCanLog;
  }
  if (camera_ != nullptr) {
    const fs::path dir = options_.out / replay::kCameraDir;
    fs::create_directories(dir, ec);
    const fs::path csv = dir / "frames.csv";
    frames_csv_ = ec ? nullptr : std::fopen(csv.c_str(), "w");
    if (frames_csv_ == nullptr) {
      last_error_ = csv.string() + ": cannot create";
      return Status::kIoError;
    }
    std::fputs("timestamp_ns,filename\n", frames_csv_);
    std::fflush(frames_csv_);
  } else {
    options_.description.camera.width = 0;  // no cameras block
  }
  write_description();
  return last_error_.empty() ? Status::kOk : Status::kIoError;
}

void Recorder::write_description() {
  convert::RecordingDescription d = options_.description;
  if (camera_ != nullptr && width_ > 0) {  // the size the camera really delivered
    d.camera.width = width_;
    d.camera.height = height_;
  }
  d.writer = "cairn-record";
  d.notes = (d.notes.empty() ? std::string{} : d.notes + "; ") + "recorded " + std::to_string(counters_.can_frames) +
            " CAN frames and " + std::to_string(counters_.camera_frames) + " camera frames";
  try {
    convert::write_recording_yaml(options_.out / "recording.yaml", d);
  } catch (const std::exception& e) {
    last_error_ = e.what();
  }
}

Status Recorder::poll() {
  const Status c = can_ != nullptr ? poll_can() : Status::kOk;
  const Status v = camera_ != nullptr ? poll_camera() : Status::kOk;
  return ok(c) ? v : c;
}

Status Recorder::poll_can() {
  std::size_t count = 0;
  const Status s = can_->receive(std::span<hal::CanFrame>(batch_), count);
  if (s != Status::kOk && s != Status::kEmpty) ++counters_.can_errors;
  char line[candump::kMaxLineLength];
  for (std::size_t i = 0; i < count; ++i) {
    candump::LineDetails details;
    details.fraction_digits = 6;  // candump -L writes microseconds
    const std::size_t n = candump::format_line(batch_[i], options_.can_interface, line, sizeof line, &details);
    if (n == 0 || std::fwrite(line, 1, n, can_log_) != n || std::fputc('\n', can_log_) == EOF) {
      ++counters_.write_errors;
      continue;
    }
    ++counters_.can_frames;
  }
  if (count > 0 && std::fflush(can_log_) != 0) ++counters_.write_errors;
  return Status::kOk;
}

Status Recorder::poll_camera() {
  hal::CameraFrame frame;
  const Status s = camera_->acquire_latest(frame);
  if (s == Status::kEmpty) return Status::kOk;
  if (s != Status::kOk) {
    ++counters_.camera_errors;
    return Status::kOk;  // drivers recover by themselves (reopen); the recorder keeps going
  }
  const std::int64_t t = frame.time.ns;
  if (t <= last_frame_ns_) {
    ++counters_.out_of_order_frames;
    (void)camera_->release(frame.handle);
    return Status::kOk;
  }
  char name[32];
  std::snprintf(name, sizeof name, "%06" PRIu64 ".pgm", counters_.camera_frames);
  const fs::path path = options_.out / replay::kCameraDir / name;
  const hal::ImageView& im = frame.image;
  // The pool's rows may be padded: write row by row into a packed copy only when they are.
  std::vector<std::uint8_t> packed;
  std::span<const std::uint8_t> pixels(im.data, static_cast<std::size_t>(im.stride) * static_cast<std::size_t>(im.height));
  if (im.stride != im.width) {
    packed.resize(static_cast<std::size_t>(im.width) * static_cast<std::size_t>(im.height));
    for (std::int32_t y = 0; y < im.height; ++y) {
      std::memcpy(packed.data() + static_cast<std::size_t>(y) * static_cast<std::size_t>(im.width),
                  im.data + static_cast<std::ptrdiff_t>(y) * im.stride, static_cast<std::size_t>(im.width));
    }
    pixels = packed;
  }
  const Status w = replay::write_pgm8(path.c_str(), im.width, im.height, pixels);
  (void)camera_->release(frame.handle);
  if (!ok(w)) {
    ++counters_.write_errors;
    return Status::kOk;
  }
  // Indexed only once the frame is on disk: a cut recording never names a missing file.
  if (std::fprintf(frames_csv_, "%" PRId64 ",%s\n", t, name) < 0 || std::fflush(frames_csv_) != 0) {
    ++counters_.write_errors;
    return Status::kOk;
  }
  if (width_ == 0) {
    width_ = im.width;
    height_ = im.height;
  }
  last_frame_ns_ = t;
  ++counters_.camera_frames;
  return Status::kOk;
}

Status Recorder::close() {
  if (can_log_ != nullptr) {
    if (std::fclose(can_log_) != 0) ++counters_.write_errors;
    can_log_ = nullptr;
  }
  if (frames_csv_ != nullptr) {
    if (std::fclose(frames_csv_) != 0) ++counters_.write_errors;
    frames_csv_ = nullptr;
  }
  write_description();
  return last_error_.empty() && counters_.write_errors == 0 ? Status::kOk : Status::kIoError;
}

}  // namespace cairn::record
