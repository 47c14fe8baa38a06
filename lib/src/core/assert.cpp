#include "ddfsam/core/assert.hpp"

#include <cstdlib>

namespace ddfsam {
namespace {

void defaultAssertHandler(const char*, const char*, int) { std::abort(); }

AssertHandler g_handler = &defaultAssertHandler;

}  // namespace

AssertHandler setAssertHandler(AssertHandler handler) {
  AssertHandler previous = g_handler;
  g_handler = handler != nullptr ? handler : &defaultAssertHandler;
  return previous;
}

void assertFailed(const char* expression, const char* file, int line) {
  g_handler(expression, file, line);
  // A handler that returns would let execution continue past a broken invariant.
  std::abort();
}

}  // namespace ddfsam
