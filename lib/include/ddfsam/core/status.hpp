// Status codes: every fallible call in the library returns one (directly or inside Result<T>).
// There are no exceptions; the first error wins and is passed up unchanged.
#pragma once

#include <cstdint>

namespace ddfsam {

enum class Status : std::uint8_t {
  kOk = 0,              ///< Success.
  kInvalidArgument,     ///< An argument is out of its documented domain (null, negative size...).
  kNonFinite,           ///< A value is NaN or infinite.
  kNonPositiveSigma,    ///< A standard deviation or information matrix is not positive (definite).
  kCapacityExceeded,    ///< A fixed capacity from Config would be exceeded; nothing was changed.
  kOutOfMemory,         ///< The caller's buffer or a solver workspace is too small.
  kNotFound,            ///< An id or index does not exist (unknown pose, unknown landmark).
  kAlreadyExists,       ///< An id that must be unique is already present.
  kNotInitialized,      ///< The object was used before a successful init().
  kSingular,            ///< A linear system is rank deficient (a variable is not determined).
  kDegenerate,          ///< A geometric configuration has no defined answer (zero range...).
  kNotConverged,        ///< An iterative method stopped at its iteration limit.
  kDiverged,            ///< An iterative method could not reduce its cost (trust region collapsed).
};

/// Short, stable, human-readable name of a status ("ok", "capacity_exceeded", ...).
const char* statusName(Status status);

}  // namespace ddfsam

/// Evaluates a Status expression and returns it from the calling function if it is not kOk.
#define DDF_TRY(expr)                                       \
  do {                                                      \
    const ::ddfsam::Status ddf_try_status_ = (expr);        \
    if (ddf_try_status_ != ::ddfsam::Status::kOk) return ddf_try_status_; \
  } while (0)
