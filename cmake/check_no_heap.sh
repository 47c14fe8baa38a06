#!/usr/bin/env bash
# Usage: check_no_heap.sh LIB.a [NM]
#
# The library promises never to allocate from the heap and never to throw. This checks the promise
# on the built archive: it lists the symbols the archive's objects need from elsewhere
# (`NM -C --undefined-only`) and fails if any of them is a heap or exception entry point.
#
# Forbidden (undefined, strong or weak):
#   heap         malloc calloc realloc free aligned_alloc posix_memalign memalign valloc pvalloc
#                strdup strndup, newlib's _malloc_r _calloc_r _realloc_r _free_r _memalign_r,
#                operator new / new[] / delete / delete[] (every overload)
#   exceptions   __cxa_allocate_exception __cxa_throw __cxa_rethrow __cxa_begin_catch
#                __cxa_end_catch __gxx_personality_v0 / _sj0, and libstdc++'s throwing helpers
#                std::__throw_* (what std::vector, std::string, std::function, ... call on errors)
# Note: `operator delete` is referenced by the deleting destructor of any class with a *virtual*
# destructor, even if nothing is ever deleted. Give interface bases a protected non-virtual
# destructor instead (objects here live in arenas or static storage and are never deleted
# through a base pointer).
#
# NM defaults to `nm`; pass the cross toolchain's nm for a cross-built archive (CMake's ${CMAKE_NM}).
# Exit status: 0 clean, 1 forbidden symbols found (listed on stdout), 2 usage error or nm failed.
set -euo pipefail

if [ $# -lt 1 ] || [ $# -gt 2 ]; then
  echo "usage: $0 LIB.a [NM]" >&2
  exit 2
fi
lib=$1
nm_tool=${2:-nm}

if [ ! -f "$lib" ]; then
  echo "check_no_heap: no such file: $lib" >&2
  exit 2
fi
if ! command -v "$nm_tool" >/dev/null 2>&1; then
  echo "check_no_heap: nm not found: $nm_tool" >&2
  exit 2
fi

if ! listing=$("$nm_tool" -C --undefined-only "$lib" 2>&1); then
  printf '%s\n' "$listing" >&2
  echo "check_no_heap: '$nm_tool' failed on $lib" >&2
  exit 2
fi

# nm prints "member.o:" headers, then lines "<spaces>U name" (or "w name" for weak references).
# Print "member: name" for each forbidden name.
bad=$(printf '%s\n' "$listing" | awk '
  /:$/ && NF == 1 { member = substr($0, 1, length($0) - 1); next }
  $1 == "U" || $1 == "w" {
    name = $0
    sub(/^[ \t]*[Uw][ \t]+/, "", name)
    if (name ~ /^(malloc|calloc|realloc|free|aligned_alloc|posix_memalign|memalign|valloc|pvalloc|strdup|strndup)$/ ||
        name ~ /^_(malloc|calloc|realloc|free|memalign)_r$/ ||
        name ~ /^operator (new|delete)(\[\])?\(/ ||
        name ~ /^__cxa_(allocate_exception|throw|rethrow|begin_catch|end_catch)$/ ||
        name ~ /^__gxx_personality_(v0|sj0)$/ ||
        name ~ /^std::__throw_/)
      printf "%s: %s\n", (member == "" ? "-" : member), name
  }')

if [ -n "$bad" ]; then
  echo "check_no_heap: FAIL: $lib references heap or exception symbols:"
  printf '%s\n' "$bad" | sed 's/^/  /'
  if grep -q ': operator delete' <<<"$bad"; then
    echo "(operator delete without operator new usually comes from a virtual destructor's deleting"
    echo " destructor: make the base's destructor protected and non-virtual)"
  fi
  exit 1
fi
members=$(printf '%s\n' "$listing" | grep -c ':$' || true)
echo "check_no_heap: OK: $lib ($members objects) references no heap or exception symbols"
