// Canary for cmake/check_no_heap.sh: every call here is one the library must never make, so the
// check has to reject the archive built from this file. Declared by hand so that it compiles with
// or without -fno-exceptions. Never linked into a program.
#include <cstddef>
#include <cstdlib>
#include <new>

extern "C" void* __cxa_allocate_exception(std::size_t);
extern "C" void __cxa_throw(void*, void*, void (*)(void*));

void* ddfsam_canary_allocates(std::size_t n) {
  void* p = std::malloc(n);
  void* q = ::operator new(n);
  ::operator delete(q);
  return p;
}

void ddfsam_canary_throws() { __cxa_throw(__cxa_allocate_exception(sizeof(int)), nullptr, nullptr); }
