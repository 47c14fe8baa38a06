// Catching DDF_ASSERT in tests: a handler that records the failure and longjmps back to
// assertFires(). The code run under assertFires() must not hold automatic objects with
// non-trivial destructors at the point of failure (longjmp skips them).
#pragma once

#include <csetjmp>

#include "ddfsam/core/assert.hpp"

namespace ddfsam::test {

struct AssertRecord {
  int count = 0;
  const char* expression = nullptr;
  const char* file = nullptr;
  int line = 0;
};

inline AssertRecord g_assert_record;
inline std::jmp_buf g_assert_jump;

[[noreturn]] inline void jumpingAssertHandler(const char* expression, const char* file, int line) {
  ++g_assert_record.count;
  g_assert_record.expression = expression;
  g_assert_record.file = file;
  g_assert_record.line = line;
  std::longjmp(g_assert_jump, 1);
}

/// Runs fn() with jumpingAssertHandler installed; true if a DDF_ASSERT fired inside it. The
/// previous handler is restored either way.
template <typename Fn>
bool assertFires(Fn&& fn) {
  g_assert_record = AssertRecord{};
  const AssertHandler previous = setAssertHandler(&jumpingAssertHandler);
  volatile bool fired = false;
  if (setjmp(g_assert_jump) == 0) {
    fn();
  } else {
    fired = true;
  }
  setAssertHandler(previous);
  return fired;
}

}  // namespace ddfsam::test
