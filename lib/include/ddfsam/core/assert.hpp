// DDF_ASSERT: checks of programming errors (broken invariants), never of bad input, which gets
// a Status instead. A failed check calls a replaceable handler; the default one aborts.
#pragma once

namespace ddfsam {

/// Called with the failed expression and its location. It must not return normally on a real
/// target (abort, reset, or log and halt); tests may install one that records and longjmps.
using AssertHandler = void (*)(const char* expression, const char* file, int line);

/// Installs `handler` (nullptr restores the default) and returns the previous one.
AssertHandler setAssertHandler(AssertHandler handler);

/// Calls the installed handler; used by DDF_ASSERT.
void assertFailed(const char* expression, const char* file, int line);

}  // namespace ddfsam

// Checks stay on in release builds: the cost is a compare and a predictable branch, and a
// silently broken invariant on a robot is worse than a halt. Define DDFSAM_DISABLE_ASSERTS to
// compile them out.
#if defined(DDFSAM_DISABLE_ASSERTS)
#define DDF_ASSERT(cond) ((void)0)
#else
#define DDF_ASSERT(cond) \
  ((cond) ? (void)0 : ::ddfsam::assertFailed(#cond, __FILE__, __LINE__))
#endif
