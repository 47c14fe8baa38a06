#include "ddfsam/factors/noise.hpp"

#include <cmath>

namespace ddfsam::factors {

Status sqrtInformation3(const Mat3& information, Mat3* U) {
  if (U == nullptr) return Status::kInvalidArgument;
  if (!allFinite(information)) return Status::kNonFinite;
  // Upper Cholesky, row by row: info(i,j) = sum_k U(k,i) U(k,j).
  Mat3 u = Mat3::Zero();
  for (int i = 0; i < 3; ++i) {
    Scalar diag = information(i, i);
    for (int k = 0; k < i; ++k) diag -= u(k, i) * u(k, i);
    // Relative test: a pivot that is rounding noise of the original diagonal is not definite.
    if (!(diag > Scalar(64) * kEpsilon * std::abs(information(i, i))) || !(diag > 0)) {
      return Status::kNonPositiveSigma;
    }
    u(i, i) = std::sqrt(diag);
    for (int j = i + 1; j < 3; ++j) {
      Scalar off = information(i, j);
      for (int k = 0; k < i; ++k) off -= u(k, i) * u(k, j);
      u(i, j) = off / u(i, i);
    }
  }
  *U = u;
  return Status::kOk;
}

Status sqrtInformationFromSigmas(const Vec3& sigmas, Mat3* U) {
  if (U == nullptr) return Status::kInvalidArgument;
  if (!allFinite(sigmas)) return Status::kNonFinite;
  for (int i = 0; i < 3; ++i)
    if (!(sigmas(i) > 0)) return Status::kNonPositiveSigma;
  U->setZero();
  for (int i = 0; i < 3; ++i) (*U)(i, i) = Scalar(1) / sigmas(i);
  return Status::kOk;
}

}  // namespace ddfsam::factors
