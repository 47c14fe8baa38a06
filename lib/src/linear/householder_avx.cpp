// The Householder kernel with 32-byte chunks (four doubles or eight floats), for x86-64 CPUs
// with AVX. CMake compiles this file alone with -mavx and defines DDFSAM_AVX_KERNEL; the rest of
// the library keeps the baseline instruction set, and householder.cpp calls in here only after
// checking the CPU. Without that definition the file is empty.
#if defined(DDFSAM_AVX_KERNEL)

#if !defined(__AVX__)
#error "householder_avx.cpp must be compiled with -mavx"
#endif

#include "householder_kernel.hpp"

namespace ddfsam::linear {

namespace {
typedef Scalar AvxVec __attribute__((vector_size(32)));
}  // namespace

int householderTriangularizeAvx(Scalar* a, int m, int n, int stride, int k, const int* row_end, int* pivot_of_column,
                                Scalar* work) {
  return triangularize<AvxVec>(a, m, n, stride, k, row_end, pivot_of_column, work);
}

}  // namespace ddfsam::linear

#endif  // DDFSAM_AVX_KERNEL
