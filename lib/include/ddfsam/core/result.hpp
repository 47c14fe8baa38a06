// Result<T>: a value or a non-ok Status, for functions that produce something and can fail.
// T must be trivially copyable or at least copy-constructible; no heap, no exceptions.
#pragma once

#include <new>
#include <utility>

#include "ddfsam/core/assert.hpp"
#include "ddfsam/core/status.hpp"

namespace ddfsam {

template <typename T>
class [[nodiscard]] Result {
 public:
  Result(const T& value) : status_(Status::kOk) { new (storage_) T(value); }  // NOLINT: implicit by design
  Result(Status status) : status_(status) { DDF_ASSERT(status != Status::kOk); }  // NOLINT
  Result(const Result& other) : status_(other.status_) {
    if (ok()) new (storage_) T(other.value());
  }
  Result& operator=(const Result& other) {
    if (this != &other) {
      destroy();
      status_ = other.status_;
      if (ok()) new (storage_) T(other.value());
    }
    return *this;
  }
  ~Result() { destroy(); }

  bool ok() const { return status_ == Status::kOk; }
  Status status() const { return status_; }

  /// The value; asserts that the result is ok.
  const T& value() const {
    DDF_ASSERT(ok());
    return *reinterpret_cast<const T*>(storage_);
  }
  T& value() {
    DDF_ASSERT(ok());
    return *reinterpret_cast<T*>(storage_);
  }
  /// The value if ok, otherwise `fallback`.
  T valueOr(const T& fallback) const { return ok() ? value() : fallback; }

 private:
  void destroy() {
    if (ok()) reinterpret_cast<T*>(storage_)->~T();
  }
  Status status_;
  alignas(T) unsigned char storage_[sizeof(T)];
};

}  // namespace ddfsam

/// Evaluates a Result expression; returns its status from the caller on failure, otherwise
/// move-assigns its value to `lhs` (which must already be declared).
#define DDF_ASSIGN_OR_RETURN(lhs, expr)                      \
  do {                                                       \
    auto ddf_result_ = (expr);                               \
    if (!ddf_result_.ok()) return ddf_result_.status();      \
    lhs = ddf_result_.value();                               \
  } while (0)
