// The choice of kernel table (simd.hpp): the scalar reference, SSE2 by name, or the widest this build has and this
// CPU runs.
#include <array>

#include "simd_tables.hpp"

namespace cairn::vision {

const char* simd_isa_name(SimdIsa isa) noexcept {
  switch (isa) {
    case SimdIsa::kScalar: return "scalar";
    case SimdIsa::kSse2: return "sse2";
    case SimdIsa::kAvx2: return "avx2";
    case SimdIsa::kNeon: return "neon";
  }
  return "unknown";
}

namespace simd {
namespace {

#if defined(__x86_64__)
// SSE2 is part of x86-64 and NEON of aarch64; AVX2 needs the CPU (and the OS's YMM state, which GCC's
// __builtin_cpu_supports checks through XGETBV) to have it.
bool cpu_has_avx2() noexcept {
  __builtin_cpu_init();
  return __builtin_cpu_supports("avx2") != 0;
}
#endif

struct Available {
  std::array<const Kernels*, 3> tables{};
  std::size_t count = 0;
};

Available find_available() noexcept {
  Available a;
  a.tables[a.count++] = &kScalarKernels;
#if defined(__x86_64__)
  a.tables[a.count++] = &kSse2Kernels;
  if (cpu_has_avx2()) a.tables[a.count++] = &kAvx2Kernels;
#endif
#if defined(__aarch64__)
  a.tables[a.count++] = &kNeonKernels;
#endif
  return a;
}

const Available& available() noexcept {
  static const Available a = find_available();  // init-time: the first call is in the extractor's init()
  return a;
}

}  // namespace

const Kernels& scalar_kernels() noexcept { return kScalarKernels; }

bool has_table(SimdMode mode) noexcept {
#if defined(__x86_64__)
  constexpr bool kHasSse2 = true;
#else
  constexpr bool kHasSse2 = false;
#endif
  return mode != SimdMode::kSse2 || kHasSse2;
}

const Kernels& kernels(SimdMode mode) noexcept {
  if (mode == SimdMode::kScalar) return kScalarKernels;
  if (mode == SimdMode::kSse2) {
#if defined(__x86_64__)
    return kSse2Kernels;
#else
    return kScalarKernels;
#endif
  }
  const Available& a = available();
  return *a.tables[a.count - 1];
}

std::span<const Kernels* const> available_kernels() noexcept {
  const Available& a = available();
  return {a.tables.data(), a.count};
}

}  // namespace simd
}  // namespace cairn::vision
