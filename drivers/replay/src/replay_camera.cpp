#include "cairn/replay/replay_camera.hpp"

#include <charconv>
#include <cstring>
#include <span>
#include <string_view>

#include "cairn/replay/line_reader.hpp"
#include "cairn/replay/pgm.hpp"

namespace cairn::replay {
namespace {

std::string_view trim(std::string_view s) noexcept {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t')) s.remove_suffix(1);
  return s;
}

}  // namespace

Status ReplayCamera::open(const ReplayCameraConfig& config) {
  if (config.pool_size == 0 || config.pool_size > kMaxPool) return Status::kConfig;
  if (config.max_width <= 0 || config.max_height <= 0 || config.max_width > 16384 || config.max_height > 16384) {
    return Status::kConfig;
  }
  directory_ = config.directory;
  offset_ = config.time_offset;
  index_.clear();
  names_.clear();
  bad_line_ = 0;

  LineReader lines;
  const std::string csv = directory_ + "/frames.csv";
  if (const Status s = lines.open(csv.c_str()); !ok(s)) return s;
  std::size_t longest = 0;
  for (;;) {
    std::string_view line;
    const Status s = lines.next(line);
    if (s == Status::kEmpty) break;
    if (s == Status::kIoError) return s;
    if (s == Status::kFull) {
      bad_line_ = lines.line_number();
      return Status::kInvalidInput;
    }
    line = trim(line);
    // The first line is the header; '#' lines and blank lines are allowed anywhere (EuRoC writes '#timestamp').
    if (line.empty() || line.front() == '#' || lines.line_number() == 1) continue;
    const std::size_t comma = line.find(',');
    Entry e;
    const std::string_view stamp = comma == std::string_view::npos ? line : trim(line.substr(0, comma));
    const std::string_view name = comma == std::string_view::npos ? std::string_view{} : trim(line.substr(comma + 1));
    const auto [end, ec] = std::from_chars(stamp.data(), stamp.data() + stamp.size(), e.time_ns);
    if (ec != std::errc{} || end != stamp.data() + stamp.size() || name.empty() || e.time_ns < 0 ||
        (!index_.empty() && e.time_ns <= index_.back().time_ns)) {
      bad_line_ = lines.line_number();
      return Status::kInvalidInput;
    }
    e.name_offset = static_cast<std::uint32_t>(names_.size());
    e.name_length = static_cast<std::uint32_t>(name.size());
    names_.insert(names_.end(), name.begin(), name.end());
    longest = name.size() > longest ? name.size() : longest;
    index_.push_back(e);
  }
  path_.assign(directory_.size() + 1 + longest + 1, '\0');
  std::memcpy(path_.data(), directory_.data(), directory_.size());
  path_[directory_.size()] = '/';

  max_width_ = config.max_width;
  max_height_ = config.max_height;
  slot_bytes_ = static_cast<std::size_t>(max_width_) * static_cast<std::size_t>(max_height_);
  if (const Status s = pool_.init(config.pool_size, max_width_, max_height_); !ok(s)) return s;
  scratch_ = std::make_unique<std::uint8_t[]>(2 * slot_bytes_);
  next_ = 0;
  started_ = false;
  counters_ = hal::CameraCounters{};
  return Status::kOk;
}

Status ReplayCamera::start() noexcept {
  if (!pool_.initialised()) return Status::kConfig;
  started_ = true;
  return Status::kOk;
}

Status ReplayCamera::stop() noexcept {
  started_ = false;
  return Status::kOk;
}

Status ReplayCamera::acquire_latest(hal::CameraFrame& out) noexcept {
  if (!started_ || next_ >= index_.size()) return Status::kEmpty;
  const Timestamp now = clock_.now();
  if (frame_time(next_) > now) return Status::kEmpty;
  std::size_t newest = next_;
  while (newest + 1 < index_.size() && frame_time(newest + 1) <= now) ++newest;

  std::uint32_t slot = 0;
  if (!ok(pool_.claim(slot))) {
    ++counters_.pool_exhausted;
    return Status::kFull;
  }
  counters_.drops += newest - next_;
  next_ = newest + 1;

  const Entry& e = index_[newest];
  std::memcpy(path_.data() + directory_.size() + 1, names_.data() + e.name_offset, e.name_length);
  path_[directory_.size() + 1 + e.name_length] = '\0';
  std::uint8_t* const pixels = pool_.data(slot);
  PgmInfo info;
  const Status read = read_pgm(path_.data(), max_width_, max_height_, std::span<std::uint8_t>(pixels, slot_bytes_),
                               std::span<std::uint8_t>(scratch_.get(), 2 * slot_bytes_), info);
  if (!ok(read)) {
    pool_.abandon(slot);
    ++counters_.incomplete;
    return Status::kInvalidInput;
  }
  ++counters_.frames;
  out.handle = slot;
  out.time = frame_time(newest);
  out.sequence = newest;
  out.source_format = info.sixteen_bit() ? hal::PixelFormat::kMono16 : hal::PixelFormat::kMono8;
  out.image = hal::ImageView{pixels, info.width, info.height, info.width};
  return Status::kOk;
}

Status ReplayCamera::release(std::uint32_t handle) noexcept { return pool_.release(handle); }

}  // namespace cairn::replay
