#pragma once
// Counting the process's heap calls: the one interposition layer behind cairn-fsw's "heap allocations after init"
// (fsw/app heap_counter.hpp) and the tests' allocation guard (tests/support alloc_guard.hpp). The OBJECT library
// cairn_heap_calls defines malloc & co. and every replaceable operator new/delete for the whole executable,
// forwarding to glibc's own entry points; in sanitizer builds (CAIRN_SANITIZE) ASan owns those, and its allocator
// hooks report instead. Link it into an executable only, never into a library archive whose definitions might be
// left behind (the two users above carry its object file to the executables that link them).
//
// Counting is per thread: while a thread has armed it, only that thread's calls count (a library's own thread,
// Aravis/GLib, may allocate: ARCHITECTURE.md, "Memory"). Nothing here allocates.
#include <cstdint>

namespace cairn {

// The counting rules are the same with and without sanitizers: realloc of a live block counts one allocation and
// one deallocation (realloc(p, 0) only the deallocation); free(nullptr) and delete of a null pointer count nothing.
struct HeapCalls {
  std::uint64_t allocations = 0;    // malloc, calloc, realloc, posix_memalign, aligned_alloc, memalign, valloc,
                                    // pvalloc, operator new
  std::uint64_t deallocations = 0;  // free, operator delete
  [[nodiscard]] std::uint64_t total() const noexcept { return allocations + deallocations; }
};

// Starts counting (from zero) on the calling thread.
void heap_calls_arm() noexcept;
// Stops counting on the calling thread; the counts are kept.
void heap_calls_disarm() noexcept;
// The calling thread's counts since it last armed.
[[nodiscard]] HeapCalls heap_calls_counted() noexcept;
// True when the heap calls really are intercepted: probed with an allocation and a release made inside the C
// library. The caller's armed state and counts are left as they were.
[[nodiscard]] bool heap_calls_intercepted() noexcept;

}  // namespace cairn
