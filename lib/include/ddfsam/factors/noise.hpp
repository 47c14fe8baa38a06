// Gaussian noise in square-root (whitening) form: a residual e becomes U e, with U upper
// triangular and U^T U = information. Whitened residuals are what the solver minimizes.
#pragma once

#include "ddfsam/core/matrix.hpp"
#include "ddfsam/core/status.hpp"

namespace ddfsam::factors {

/// The upper-triangular U with U^T U = information (Cholesky), for a 3x3 information matrix.
/// Uses the upper triangle only. kNonFinite for NaN/Inf, kNonPositiveSigma unless positive
/// definite. `U` is untouched on failure.
Status sqrtInformation3(const Mat3& information, Mat3* U);

/// Diagonal square-root information from standard deviations; kNonPositiveSigma if any sigma is
/// not strictly positive, kNonFinite for NaN/Inf.
Status sqrtInformationFromSigmas(const Vec3& sigmas, Mat3* U);

}  // namespace ddfsam::factors
