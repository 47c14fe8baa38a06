#include "ddfsam/core/status.hpp"

namespace ddfsam {

const char* statusName(Status status) {
  switch (status) {
    case Status::kOk: return "ok";
    case Status::kInvalidArgument: return "invalid_argument";
    case Status::kNonFinite: return "non_finite";
    case Status::kNonPositiveSigma: return "non_positive_sigma";
    case Status::kCapacityExceeded: return "capacity_exceeded";
    case Status::kOutOfMemory: return "out_of_memory";
    case Status::kNotFound: return "not_found";
    case Status::kAlreadyExists: return "already_exists";
    case Status::kNotInitialized: return "not_initialized";
    case Status::kSingular: return "singular";
    case Status::kDegenerate: return "degenerate";
    case Status::kNotConverged: return "not_converged";
    case Status::kDiverged: return "diverged";
  }
  return "unknown_status";
}

}  // namespace ddfsam
