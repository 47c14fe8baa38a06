#!/usr/bin/env bash
# Usage: check_no_heap_selftest.sh BAD.a GOOD.a [NM]
# Proves that cmake/check_no_heap.sh can fail: it must reject BAD.a (built from
# cmake/no_heap_canary/bad.cpp: malloc, operator new/delete, __cxa_throw) with exit 1, naming each
# of those symbols, and accept GOOD.a (placement new, libm, memcpy) with exit 0.
set -euo pipefail
here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
check=$here/check_no_heap.sh
bad_lib=$1
good_lib=$2
nm_tool=${3:-nm}
fail=0

rc=0
out=$("$check" "$bad_lib" "$nm_tool" 2>&1) || rc=$?
printf '%s\n' "$out"
if [ "$rc" -ne 1 ]; then
  echo "selftest: FAIL: expected exit 1 on $bad_lib, got $rc"
  fail=1
fi
for sym in 'malloc' 'operator new(' 'operator delete(' '__cxa_allocate_exception' '__cxa_throw'; do
  if ! grep -qF ": $sym" <<<"$out"; then
    echo "selftest: FAIL: '$sym' not reported for $bad_lib"
    fail=1
  fi
done

rc=0
out=$("$check" "$good_lib" "$nm_tool" 2>&1) || rc=$?
printf '%s\n' "$out"
if [ "$rc" -ne 0 ]; then
  echo "selftest: FAIL: expected exit 0 on $good_lib, got $rc"
  fail=1
fi

[ "$fail" -eq 0 ] && echo "selftest: OK: the check rejects the heap/throw canary and accepts the clean one"
exit "$fail"
