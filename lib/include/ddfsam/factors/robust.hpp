// Robust kernels (M-estimators) on a whitened residual r, applied by iteratively reweighted least
// squares: each linearization scales the factor's rows by sqrt(w(||r||)), and the optimizer judges
// steps by the robust cost rho(||r||). Real data needs them: MRCLAM has runs of sightings with a
// correct range and a bearing about pi off.
#pragma once

#include <cmath>

#include "ddfsam/core/matrix.hpp"
#include "ddfsam/core/status.hpp"

namespace ddfsam::factors {

enum class RobustType : std::uint8_t {
  kNone = 0,  ///< Plain least squares: rho(e) = e^2 / 2, w = 1.
  kHuber,     ///< Quadratic up to k, linear beyond: w = min(1, k / e).
  kCauchy,    ///< rho(e) = k^2/2 log(1 + (e/k)^2), w = 1 / (1 + (e/k)^2).
};

struct RobustKernel {
  RobustType type = RobustType::kNone;
  Scalar k = 1;  ///< Threshold in whitened units (sigmas).

  /// kInvalidArgument unless k is finite and > 0 (for kNone, k is ignored).
  static Status make(RobustType type, Scalar k, RobustKernel* out) {
    if (out == nullptr) return Status::kInvalidArgument;
    if (type != RobustType::kNone && !(k > 0 && isFinite(k))) return Status::kInvalidArgument;
    out->type = type;
    out->k = type == RobustType::kNone ? Scalar(1) : k;
    return Status::kOk;
  }

  /// rho(e) for e = sqrt(squared_norm); equals squared_norm / 2 for kNone.
  Scalar cost(Scalar squared_norm) const {
    switch (type) {
      case RobustType::kHuber: {
        const Scalar e = std::sqrt(squared_norm);
        return e <= k ? Scalar(0.5) * squared_norm : k * (e - Scalar(0.5) * k);
      }
      case RobustType::kCauchy:
        return Scalar(0.5) * k * k * std::log1p(squared_norm / (k * k));
      case RobustType::kNone:
        break;
    }
    return Scalar(0.5) * squared_norm;
  }

  /// The IRLS weight w(e) = rho'(e) / e, in (0, 1].
  Scalar weight(Scalar squared_norm) const {
    switch (type) {
      case RobustType::kHuber: {
        const Scalar e = std::sqrt(squared_norm);
        return e <= k ? Scalar(1) : k / e;
      }
      case RobustType::kCauchy:
        return Scalar(1) / (Scalar(1) + squared_norm / (k * k));
      case RobustType::kNone:
        break;
    }
    return Scalar(1);
  }
};

}  // namespace ddfsam::factors
