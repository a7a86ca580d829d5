// The heap counter of cairn-fsw (heap_counter.hpp): the allocations of fsw/core's heap-call counter
// (cairn/core/heap_calls.hpp), which interposes malloc & co. and operator new/delete for the whole executable, or
// installs ASan's allocator hooks in sanitizer builds.
#include "cairn/app/heap_counter.hpp"

#include "cairn/core/heap_calls.hpp"

namespace cairn::app {

void heap_counter_arm() noexcept { heap_calls_arm(); }

void heap_counter_disarm() noexcept { heap_calls_disarm(); }

std::uint64_t heap_counter_allocations() noexcept { return heap_calls_counted().allocations; }

bool heap_counter_active() noexcept { return heap_calls_intercepted(); }

}  // namespace cairn::app
