// The heap-call counter (heap_calls.hpp). Two ways to see every heap call of the process:
//  - normal builds: this object file defines malloc & co. and every replaceable operator new/delete. Being part of
//    the executable, its definitions interpose the C library's for the whole process (shared libraries included)
//    and forward to glibc's own entry points (__libc_malloc, ...). glibc 2.34+ has no __malloc_hook any more.
//  - sanitizer builds (CAIRN_HEAP_CALLS_SANITIZER_HOOKS=1): ASan owns malloc and new, so defining them here would
//    clash; instead ASan's allocator hooks report every allocation and deallocation, operator new included.
// Counting is per thread: the armed flag and the counters are thread_local, so a library's own thread (Aravis,
// GLib) may allocate while the executive's thread is watched (ARCHITECTURE.md, "Memory").
// Nothing here may allocate or call anything that might: the counters are plain TLS integers with no constructor
// (no TLS wrapper, no lazy initialisation), and no dlsym is needed because glibc exports __libc_*.
#include "cairn/core/heap_calls.hpp"

#include <cerrno>
#include <cstddef>
#include <cstdlib>
#include <cstring>
#include <new>

namespace {

struct ThreadCounters {
  bool armed;
  std::uint64_t allocations;
  std::uint64_t deallocations;
};

// initial-exec: the variable lives in the executable's static TLS block, so touching it never calls
// __tls_get_addr (which may itself allocate for dynamically loaded modules).
__attribute__((tls_model("initial-exec"))) constinit thread_local ThreadCounters t_counters{false, 0, 0};

inline void note_allocation() noexcept {
  if (t_counters.armed) ++t_counters.allocations;
}
inline void note_deallocation() noexcept {
  if (t_counters.armed) ++t_counters.deallocations;
}

}  // namespace

#if defined(CAIRN_HEAP_CALLS_SANITIZER_HOOKS) && CAIRN_HEAP_CALLS_SANITIZER_HOOKS

#if __has_include(<sanitizer/allocator_interface.h>)
#include <sanitizer/allocator_interface.h>
#else
// GCC 12 ships the function in libasan but not this header (clang does); the declaration is the documented one.
extern "C" int __sanitizer_install_malloc_and_free_hooks(void (*malloc_hook)(const volatile void*, std::size_t),
                                                         void (*free_hook)(const volatile void*));
#endif

namespace {

void sanitizer_malloc_hook(const volatile void* /*ptr*/, std::size_t /*size*/) { note_allocation(); }
void sanitizer_free_hook(const volatile void* /*ptr*/) { note_deallocation(); }

// Installed during static initialisation so the hooks are in place before anything arms the counter.
const bool g_hooks_installed =
    __sanitizer_install_malloc_and_free_hooks(&sanitizer_malloc_hook, &sanitizer_free_hook) != 0;

}  // namespace

#else  // interpose malloc & co.

extern "C" {
void* __libc_malloc(std::size_t size) noexcept;
void* __libc_calloc(std::size_t count, std::size_t size) noexcept;
void* __libc_realloc(void* ptr, std::size_t size) noexcept;
void* __libc_memalign(std::size_t alignment, std::size_t size) noexcept;
void* __libc_valloc(std::size_t size) noexcept;
void* __libc_pvalloc(std::size_t size) noexcept;
void __libc_free(void* ptr) noexcept;
}

namespace {

constexpr bool is_power_of_two(std::size_t v) noexcept { return v != 0 && (v & (v - 1)) == 0; }

void* counted_malloc(std::size_t size) noexcept {
  note_allocation();
  return __libc_malloc(size);
}

// Freeing a null pointer touches no heap; ASan's hooks do not report it either, so both modes agree.
void counted_free(void* ptr) noexcept {
  if (ptr == nullptr) return;
  note_deallocation();
  __libc_free(ptr);
}

void* counted_memalign(std::size_t alignment, std::size_t size) noexcept {
  note_allocation();
  return __libc_memalign(alignment, size);
}

// The operator new contract: loop on the new_handler, throw std::bad_alloc when there is none.
void* throwing_new(std::size_t size, std::size_t alignment) {
  if (size == 0) size = 1;
  note_allocation();
  for (;;) {
    void* p = alignment <= alignof(std::max_align_t) ? __libc_malloc(size) : __libc_memalign(alignment, size);
    if (p != nullptr) return p;
    std::new_handler handler = std::get_new_handler();
    if (handler == nullptr) throw std::bad_alloc();
    handler();
  }
}

void* nothrow_new(std::size_t size, std::size_t alignment) noexcept {
  try {
    return throwing_new(size, alignment);
  } catch (...) {
    return nullptr;
  }
}

}  // namespace

extern "C" {

void* malloc(std::size_t size) noexcept { return counted_malloc(size); }

void free(void* ptr) noexcept { counted_free(ptr); }

void* calloc(std::size_t count, std::size_t size) noexcept {
  note_allocation();
  return __libc_calloc(count, size);
}

// realloc is an allocation, and also releases the old block when there was one (realloc(p, 0) only releases it);
// ASan reports it the same way, as a malloc hook plus a free hook.
void* realloc(void* ptr, std::size_t size) noexcept {
  if (ptr != nullptr) note_deallocation();
  if (ptr == nullptr || size != 0) note_allocation();
  return __libc_realloc(ptr, size);
}

int posix_memalign(void** out, std::size_t alignment, std::size_t size) noexcept {
  if (!is_power_of_two(alignment) || alignment % sizeof(void*) != 0) return EINVAL;
  void* p = counted_memalign(alignment, size);
  if (p == nullptr) return ENOMEM;
  *out = p;
  return 0;
}

void* aligned_alloc(std::size_t alignment, std::size_t size) noexcept {
  if (!is_power_of_two(alignment)) {
    errno = EINVAL;
    return nullptr;
  }
  return counted_memalign(alignment, size);
}

void* memalign(std::size_t alignment, std::size_t size) noexcept { return counted_memalign(alignment, size); }

void* valloc(std::size_t size) noexcept {
  note_allocation();
  return __libc_valloc(size);
}

void* pvalloc(std::size_t size) noexcept {
  note_allocation();
  return __libc_pvalloc(size);
}

}  // extern "C"

// Every replaceable allocation function of [new.delete] (C++20): plain, array, nothrow, aligned, sized.
void* operator new(std::size_t size) { return throwing_new(size, 0); }
void* operator new[](std::size_t size) { return throwing_new(size, 0); }
void* operator new(std::size_t size, const std::nothrow_t&) noexcept { return nothrow_new(size, 0); }
void* operator new[](std::size_t size, const std::nothrow_t&) noexcept { return nothrow_new(size, 0); }
void* operator new(std::size_t size, std::align_val_t al) { return throwing_new(size, static_cast<std::size_t>(al)); }
void* operator new[](std::size_t size, std::align_val_t al) {
  return throwing_new(size, static_cast<std::size_t>(al));
}
void* operator new(std::size_t size, std::align_val_t al, const std::nothrow_t&) noexcept {
  return nothrow_new(size, static_cast<std::size_t>(al));
}
void* operator new[](std::size_t size, std::align_val_t al, const std::nothrow_t&) noexcept {
  return nothrow_new(size, static_cast<std::size_t>(al));
}

void operator delete(void* ptr) noexcept { counted_free(ptr); }
void operator delete[](void* ptr) noexcept { counted_free(ptr); }
void operator delete(void* ptr, std::size_t) noexcept { counted_free(ptr); }
void operator delete[](void* ptr, std::size_t) noexcept { counted_free(ptr); }
void operator delete(void* ptr, const std::nothrow_t&) noexcept { counted_free(ptr); }
void operator delete[](void* ptr, const std::nothrow_t&) noexcept { counted_free(ptr); }
void operator delete(void* ptr, std::align_val_t) noexcept { counted_free(ptr); }
void operator delete[](void* ptr, std::align_val_t) noexcept { counted_free(ptr); }
void operator delete(void* ptr, std::size_t, std::align_val_t) noexcept { counted_free(ptr); }
void operator delete[](void* ptr, std::size_t, std::align_val_t) noexcept { counted_free(ptr); }
void operator delete(void* ptr, std::align_val_t, const std::nothrow_t&) noexcept { counted_free(ptr); }
void operator delete[](void* ptr, std::align_val_t, const std::nothrow_t&) noexcept { counted_free(ptr); }

#endif  // CAIRN_HEAP_CALLS_SANITIZER_HOOKS

namespace cairn {

void heap_calls_arm() noexcept {
  t_counters.allocations = 0;
  t_counters.deallocations = 0;
  t_counters.armed = true;
}

void heap_calls_disarm() noexcept { t_counters.armed = false; }

HeapCalls heap_calls_counted() noexcept { return HeapCalls{t_counters.allocations, t_counters.deallocations}; }

bool heap_calls_intercepted() noexcept {
#if defined(CAIRN_HEAP_CALLS_SANITIZER_HOOKS) && CAIRN_HEAP_CALLS_SANITIZER_HOOKS
  if (!g_hooks_installed) return false;
#endif
  // Probe with a heap call made from inside the C library (strdup calls malloc through the PLT), through volatile
  // pointers so that the compiler cannot elide the pair. The caller's armed state and counts are restored.
  const ThreadCounters saved = t_counters;
  char* (*volatile duplicate)(const char*) noexcept = &strdup;
  void (*volatile release)(void*) noexcept = &std::free;
  t_counters = ThreadCounters{true, 0, 0};
  char* copy = duplicate("cairn");
  release(copy);
  const ThreadCounters seen = t_counters;
  t_counters = saved;
  return copy != nullptr && seen.allocations == 1 && seen.deallocations == 1;
}

}  // namespace cairn
