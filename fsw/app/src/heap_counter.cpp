// The heap counter of cairn-fsw: see heap_counter.hpp. Being part of the executable, these definitions interpose
// the C library's for the whole process (shared libraries included) and forward to glibc's own entry points
// (__libc_malloc, ...). In sanitizer builds ASan owns malloc and new; its allocator hooks report instead.
// Nothing here may allocate: the counters are constant-initialised initial-exec TLS integers.
#include "cairn/app/heap_counter.hpp"

#include <cerrno>
#include <cstddef>
#include <cstdlib>
#include <cstring>
#include <new>

namespace {

struct Counter {
  bool armed;
  std::uint64_t allocations;
};

__attribute__((tls_model("initial-exec"))) constinit thread_local Counter t_counter{false, 0};

inline void note() noexcept {
  if (t_counter.armed) ++t_counter.allocations;
}

}  // namespace

#if defined(CAIRN_HEAP_COUNTER_SANITIZER_HOOKS) && CAIRN_HEAP_COUNTER_SANITIZER_HOOKS

#if __has_include(<sanitizer/allocator_interface.h>)
#include <sanitizer/allocator_interface.h>
#else
extern "C" int __sanitizer_install_malloc_and_free_hooks(void (*malloc_hook)(const volatile void*, std::size_t),
                                                         void (*free_hook)(const volatile void*));
#endif

namespace {
void on_malloc(const volatile void*, std::size_t) { note(); }
void on_free(const volatile void*) {}
const bool g_hooks = __sanitizer_install_malloc_and_free_hooks(&on_malloc, &on_free) != 0;
}  // namespace

#else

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

void* counted_memalign(std::size_t alignment, std::size_t size) noexcept {
  note();
  return __libc_memalign(alignment, size);
}

void* new_impl(std::size_t size, std::size_t alignment) {
  if (size == 0) size = 1;
  note();
  for (;;) {
    void* p = alignment <= alignof(std::max_align_t) ? __libc_malloc(size) : __libc_memalign(alignment, size);
    if (p != nullptr) return p;
    std::new_handler handler = std::get_new_handler();
    if (handler == nullptr) throw std::bad_alloc();
    handler();
  }
}

void* new_nothrow(std::size_t size, std::size_t alignment) noexcept {
  try {
    return new_impl(size, alignment);
  } catch (...) {
    return nullptr;
  }
}

}  // namespace

extern "C" {
void* malloc(std::size_t size) noexcept {
  note();
  return __libc_malloc(size);
}
void free(void* ptr) noexcept { __libc_free(ptr); }
void* calloc(std::size_t count, std::size_t size) noexcept {
  note();
  return __libc_calloc(count, size);
}
void* realloc(void* ptr, std::size_t size) noexcept {
  if (ptr == nullptr || size != 0) note();
  return __libc_realloc(ptr, size);
}
int posix_memalign(void** out, std::size_t alignment, std::size_t size) noexcept {
  if (alignment == 0 || (alignment & (alignment - 1)) != 0 || alignment % sizeof(void*) != 0) return EINVAL;
  void* p = counted_memalign(alignment, size);
  if (p == nullptr) return ENOMEM;
  *out = p;
  return 0;
}
void* aligned_alloc(std::size_t alignment, std::size_t size) noexcept {
  if (alignment == 0 || (alignment & (alignment - 1)) != 0) {
    errno = EINVAL;
    return nullptr;
  }
  return counted_memalign(alignment, size);
}
void* memalign(std::size_t alignment, std::size_t size) noexcept { return counted_memalign(alignment, size); }
void* valloc(std::size_t size) noexcept {
  note();
  return __libc_valloc(size);
}
void* pvalloc(std::size_t size) noexcept {
  note();
  return __libc_pvalloc(size);
}
}  // extern "C"

void* operator new(std::size_t n) { return new_impl(n, 0); }
void* operator new[](std::size_t n) { return new_impl(n, 0); }
void* operator new(std::size_t n, const std::nothrow_t&) noexcept { return new_nothrow(n, 0); }
void* operator new[](std::size_t n, const std::nothrow_t&) noexcept { return new_nothrow(n, 0); }
void* operator new(std::size_t n, std::align_val_t a) { return new_impl(n, static_cast<std::size_t>(a)); }
void* operator new[](std::size_t n, std::align_val_t a) { return new_impl(n, static_cast<std::size_t>(a)); }
void* operator new(std::size_t n, std::align_val_t a, const std::nothrow_t&) noexcept {
  return new_nothrow(n, static_cast<std::size_t>(a));
}
void* operator new[](std::size_t n, std::align_val_t a, const std::nothrow_t&) noexcept {
  return new_nothrow(n, static_cast<std::size_t>(a));
}
void operator delete(void* p) noexcept { __libc_free(p); }
void operator delete[](void* p) noexcept { __libc_free(p); }
void operator delete(void* p, std::size_t) noexcept { __libc_free(p); }
void operator delete[](void* p, std::size_t) noexcept { __libc_free(p); }
void operator delete(void* p, const std::nothrow_t&) noexcept { __libc_free(p); }
void operator delete[](void* p, const std::nothrow_t&) noexcept { __libc_free(p); }
void operator delete(void* p, std::align_val_t) noexcept { __libc_free(p); }
void operator delete[](void* p, std::align_val_t) noexcept { __libc_free(p); }
void operator delete(void* p, std::size_t, std::align_val_t) noexcept { __libc_free(p); }
void operator delete[](void* p, std::size_t, std::align_val_t) noexcept { __libc_free(p); }
void operator delete(void* p, std::align_val_t, const std::nothrow_t&) noexcept { __libc_free(p); }
void operator delete[](void* p, std::align_val_t, const std::nothrow_t&) noexcept { __libc_free(p); }

#endif

namespace cairn::app {

void heap_counter_arm() noexcept {
  t_counter.allocations = 0;
  t_counter.armed = true;
}

void heap_counter_disarm() noexcept { t_counter.armed = false; }

std::uint64_t heap_counter_allocations() noexcept { return t_counter.allocations; }

bool heap_counter_active() noexcept {
#if defined(CAIRN_HEAP_COUNTER_SANITIZER_HOOKS) && CAIRN_HEAP_COUNTER_SANITIZER_HOOKS
  if (!g_hooks) return false;
#endif
  const Counter saved = t_counter;
  char* (*volatile duplicate)(const char*) noexcept = &strdup;
  t_counter = Counter{true, 0};
  char* copy = duplicate("cairn");
  const std::uint64_t seen = t_counter.allocations;
  t_counter = saved;
  std::free(copy);
  return copy != nullptr && seen == 1;
}

}  // namespace cairn::app
