#pragma once
// Reports a condition that can last (frames dropping, sends failing, inputs refused) as events without flooding
// the link: one event when it begins, then at most one per interval carrying the count since the previous one,
// and one when it ends (the condition cleared, or nothing happened for a whole interval) carrying the episode's
// total. A long outage costs one event per interval, a flapping one at most one per interval. No heap.
#include <cstdint>

#include "cairn/core/time.hpp"

namespace cairn::integrity {

enum class EpisodePhase : std::uint8_t { kBegan = 0, kContinuing = 1, kEnded = 2 };

struct EpisodeReport {
  bool due = false;
  EpisodePhase phase = EpisodePhase::kBegan;
  std::uint64_t count = 0;   // occurrences since the previous report of this episode
  std::uint64_t total = 0;   // occurrences of the whole episode so far
};

class EpisodeLimiter {
 public:
  explicit constexpr EpisodeLimiter(Duration interval = Duration::seconds(1)) noexcept : interval_(interval) {}

  // `occurrences` new since the previous call; `cleared`: the condition is known to be over (a send succeeded).
  // Call it regularly (every telemetry run): an episode also ends after a quiet interval.
  [[nodiscard]] EpisodeReport update(Timestamp now, std::uint64_t occurrences, bool cleared = false) noexcept {
    EpisodeReport r;
    if (occurrences > 0) {
      pending_ += occurrences;
      total_ += occurrences;
      last_occurrence_ = now;
      if (!active_) {
        active_ = true;
        r.phase = EpisodePhase::kBegan;
      } else if (now - last_report_ >= interval_) {
        r.phase = EpisodePhase::kContinuing;
      } else {
        return r;
      }
    } else if (active_ && (cleared || now - last_occurrence_ >= interval_)) {
      active_ = false;
      r.phase = EpisodePhase::kEnded;
    } else {
      return r;
    }
    r.due = true;
    r.count = pending_;
    r.total = total_;
    pending_ = 0;
    last_report_ = now;
    if (r.phase == EpisodePhase::kEnded) total_ = 0;
    return r;
  }
  [[nodiscard]] bool active() const noexcept { return active_; }

 private:
  Duration interval_;
  bool active_ = false;
  Timestamp last_report_{};
  Timestamp last_occurrence_{};
  std::uint64_t pending_ = 0;
  std::uint64_t total_ = 0;
};

}  // namespace cairn::integrity
