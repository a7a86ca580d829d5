#pragma once
// The allocation guard: counts every heap call of the test process (malloc, calloc, realloc, posix_memalign,
// aligned_alloc, memalign, free, and every operator new/delete) while armed. Eigen calls malloc directly, so
// counting operator new alone would miss it. Link with the cairn_alloc_guard object library
// (cairn_add_test(... ALLOC_GUARD)); the counting itself is fsw/core's (cairn/core/heap_calls.hpp), the layer
// cairn-fsw's heap counter uses too.
#include <cstdint>

#include "cairn/core/heap_calls.hpp"

namespace cairn::test {

// Allocations and deallocations, counted by the rules of heap_calls.hpp (the same with and without sanitizers).
using AllocCounts = HeapCalls;

// Counts only on the calling thread while armed (a library's own thread may allocate; ARCHITECTURE.md).
void alloc_guard_arm() noexcept;
void alloc_guard_disarm() noexcept;
[[nodiscard]] AllocCounts alloc_guard_counts() noexcept;
// True when the guard is really linked and intercepting (a test of the guard itself checks this).
[[nodiscard]] bool alloc_guard_active() noexcept;

// Arms on construction (with the counts reset) and disarms on destruction.
class AllocGuardScope {
 public:
  AllocGuardScope() noexcept;
  ~AllocGuardScope();
  AllocGuardScope(const AllocGuardScope&) = delete;
  AllocGuardScope& operator=(const AllocGuardScope&) = delete;
  [[nodiscard]] AllocCounts counts() const noexcept { return alloc_guard_counts(); }
};

}  // namespace cairn::test

// EXPECT_NO_HEAP(statement): runs `statement` with the guard armed and fails the test if it touched the heap.
// Variadic so that a braced block with commas in it, EXPECT_NO_HEAP({ f(a, b); }), is one statement.
#define CAIRN_HEAP_CHECK_(fail_macro, ...)                                                                   \
  do {                                                                                                       \
    ::cairn::test::AllocCounts cairn_counts_{};                                                              \
    {                                                                                                        \
      ::cairn::test::AllocGuardScope cairn_scope_;                                                           \
      __VA_ARGS__;                                                                                           \
      cairn_counts_ = cairn_scope_.counts();                                                                 \
    }                                                                                                        \
    fail_macro(cairn_counts_.total(), 0u) << "heap calls inside an armed region: "                           \
                                          << cairn_counts_.allocations << " allocations, "                   \
                                          << cairn_counts_.deallocations << " deallocations";                \
  } while (false)
#define EXPECT_NO_HEAP(...) CAIRN_HEAP_CHECK_(EXPECT_EQ, __VA_ARGS__)
#define ASSERT_NO_HEAP(...) CAIRN_HEAP_CHECK_(ASSERT_EQ, __VA_ARGS__)
