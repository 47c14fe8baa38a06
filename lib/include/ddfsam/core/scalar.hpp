// The library's floating-point type, chosen at build time (DDFSAM_SCALAR=double|float).
// Every numeric interface uses ddfsam::Scalar so a float build fits FPUs without double support.
#pragma once

#include <cstddef>
#include <cstdint>

namespace ddfsam {

#if defined(DDFSAM_SCALAR_FLOAT)
using Scalar = float;
#else
using Scalar = double;
#endif

// Relative precision of Scalar; tolerances in the library are expressed against it.
constexpr Scalar kEpsilon = sizeof(Scalar) == 4 ? Scalar(1.1920929e-7) : Scalar(2.220446049250313e-16);
constexpr Scalar kPi = Scalar(3.14159265358979323846);

}  // namespace ddfsam
