// The kernel's entry point: picks the widest instantiation of householder_kernel.hpp the CPU
// runs. On x86-64 that is the AVX one where the CPU (and the OS, which must save the wider
// registers) supports it; everywhere else the one compiled for the build's own target.
#include "ddfsam/linear/householder.hpp"

#include "householder_kernel.hpp"

namespace ddfsam::linear {

namespace {

// Where the target has IEEE SIMD for Scalar, the chunks are GCC vector extensions (16 bytes:
// SSE2, AArch64 NEON); elsewhere (Cortex-M7, ARMv7, whose NEON GCC does not use for IEEE float,
// other compilers) they are plain scalars, which stay in FPU registers (generic vectors would be
// lowered through the stack there).
#if defined(__GNUC__) && (defined(__SSE2__) || defined(__aarch64__))
typedef Scalar BuildVec __attribute__((vector_size(16)));
#else
typedef Scalar BuildVec;
#endif

}  // namespace

#if defined(DDFSAM_AVX_KERNEL)
// householder_avx.cpp.
int householderTriangularizeAvx(Scalar* a, int m, int n, int stride, int k, const int* row_end, int* pivot_of_column,
                                Scalar* work);
#endif

int householderTriangularize(Scalar* a, int m, int n, int stride, int k, const int* row_end, int* pivot_of_column,
                             Scalar* work) {
#if defined(DDFSAM_AVX_KERNEL)
  // A load and a test: libgcc reads the CPU model once, in a constructor (called before that, the
  // check says no and the portable kernel runs, which gives the same result).
  if (__builtin_cpu_supports("avx")) return householderTriangularizeAvx(a, m, n, stride, k, row_end, pivot_of_column, work);
#endif
  return triangularize<BuildVec>(a, m, n, stride, k, row_end, pivot_of_column, work);
}

int householderTriangularizePortable(Scalar* a, int m, int n, int stride, int k, const int* row_end,
                                     int* pivot_of_column, Scalar* work) {
  return triangularize<BuildVec>(a, m, n, stride, k, row_end, pivot_of_column, work);
}

const char* householderKernelName() {
#if defined(DDFSAM_AVX_KERNEL)
  if (__builtin_cpu_supports("avx")) return "avx";
#endif
  if (sizeof(BuildVec) == sizeof(Scalar)) return "scalar";
#if defined(__aarch64__)
  return "neon";
#else
  return "sse2";
#endif
}

}  // namespace ddfsam::linear
