#pragma once
// The in-process heap counter of cairn-fsw (APP-11: 0 heap allocations after init, measured in-process and
// reported in health). The object library cairn_heap_counter brings fsw/core's heap-call counter
// (cairn/core/heap_calls.hpp: malloc & co. and every replaceable operator new/delete defined for the whole
// executable, or ASan's allocator hooks) and counts the allocations made by the thread that armed it (a driver
// library's own thread, Aravis/GLib, may allocate: ARCHITECTURE.md, "Memory").
// Link it into an executable only (never into a library archive, whose definitions might be left behind).
#include <cstdint>

namespace cairn::app {

// Starts counting (from zero) on the calling thread.
void heap_counter_arm() noexcept;
// Stops counting; the count is kept.
void heap_counter_disarm() noexcept;
// malloc, calloc, realloc, posix_memalign, aligned_alloc, memalign, valloc and operator new calls since arming,
// made by the arming thread.
[[nodiscard]] std::uint64_t heap_counter_allocations() noexcept;
// True when the counter really intercepts heap calls (probed with a C-library allocation).
[[nodiscard]] bool heap_counter_active() noexcept;

}  // namespace cairn::app
