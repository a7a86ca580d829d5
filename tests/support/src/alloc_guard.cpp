// The allocation guard (tests only): the tests' view of fsw/core's heap-call counter (cairn/core/heap_calls.hpp),
// which interposes malloc & co. and operator new/delete, or installs ASan's allocator hooks in sanitizer builds.
#include "cairn/test/alloc_guard.hpp"

namespace cairn::test {

void alloc_guard_arm() noexcept { heap_calls_arm(); }

void alloc_guard_disarm() noexcept { heap_calls_disarm(); }

AllocCounts alloc_guard_counts() noexcept { return heap_calls_counted(); }

bool alloc_guard_active() noexcept { return heap_calls_intercepted(); }

AllocGuardScope::AllocGuardScope() noexcept { alloc_guard_arm(); }
AllocGuardScope::~AllocGuardScope() { alloc_guard_disarm(); }

}  // namespace cairn::test
