#!/usr/bin/env bash
# Builds the libFuzzer targets of tests/fuzz/ with clang++ (-fsanitize=fuzzer,address,undefined)
# and runs each for $FUZZ_SECONDS seconds (default 60) on a copy of its seed corpus
# (tests/fuzz/corpus/<name>/); fails on any crash, sanitizer report, leak, timeout or oversized
# allocation. Not part of the CMake build.
#
#   tests/fuzz/run_fuzzers.sh [build_dir]        # default build/fuzz (relative to the repo root)
#   FUZZ_SECONDS=300 tests/fuzz/run_fuzzers.sh /tmp/fuzz
#
# Environment: CXX (default clang++, else clang++-14), FUZZ_SECONDS, FUZZ_JOBS (parallel fuzzing
# processes per target, default 1). Findings are written to <build_dir>/artifacts/<name>/.
set -euo pipefail

here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
root="$(cd "$here/../.." && pwd)"
build="${1:-build/fuzz}"
case "$build" in /*) ;; *) build="$root/$build" ;; esac
seconds="${FUZZ_SECONDS:-60}"
jobs="${FUZZ_JOBS:-1}"

cxx="${CXX:-}"
if [ -z "$cxx" ]; then
  if command -v clang++ >/dev/null 2>&1; then cxx=clang++; else cxx=clang++-14; fi
fi
command -v "$cxx" >/dev/null 2>&1 || { echo "run_fuzzers.sh: $cxx not found (apt-get install -y clang libclang-rt-dev)" >&2; exit 2; }

# Target name -> the sources it needs besides tests/fuzz/fuzz_<name>.cpp (paths from the repo root;
# the blob decoder takes the whole wire module, whatever its files).
declare -A sources=(
  [scenario_reader]="sim_host/src/scenario_io.cpp"
  [blob_decode]="$(cd "$root" && echo lib/src/wire/*.cpp) lib/src/core/crc32c.cpp lib/src/condensed/condensed_graph.cpp lib/src/core/arena.cpp lib/src/core/assert.cpp lib/src/core/status.cpp"
  [message_decode]="lib/src/comms/messages.cpp lib/src/comms/protocol.cpp lib/src/comms/slot_cache.cpp lib/src/core/crc32c.cpp lib/src/core/arena.cpp lib/src/core/assert.cpp lib/src/core/status.cpp"
)

flags=(-std=c++17 -g -O1 -fno-omit-frame-pointer
       -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=all
       -I"$root/lib/include" -I"$root/sim_host/include" -isystem /usr/include/eigen3)

mkdir -p "$build"
# Tokens of the formats, so that the fuzzer reaches past the tag dispatch quickly.
dict="$build/scenario.dict"
cat > "$dict" <<'DICT'
"VERTEX_SE2"
"EDGE_SE2"
"BR"
"FRAME"
"POSE"
"LANDMARK"
"VERTEX_XY"
"#"
"\x0d\x0a"
"\x09"
"nan"
"inf"
"-1"
"1e30"
"65535"
"65536"
"9999999"
"10000000"
"99999999999"
"0x1p3"
"1e-320"
DICT

status=0
for name in "${!sources[@]}"; do
  exe="$build/fuzz_$name"
  echo "== building fuzz_$name"
  srcs=("$here/fuzz_$name.cpp")
  for s in ${sources[$name]}; do srcs+=("$root/$s"); done
  "$cxx" "${flags[@]}" "${srcs[@]}" -o "$exe"

  # libFuzzer adds what it finds to the first corpus directory: a scratch copy, not the seeds.
  work="$build/corpus/$name"
  artifacts="$build/artifacts/$name"
  mkdir -p "$work" "$artifacts"
  cp -n "$here/corpus/$name"/* "$work"/ 2>/dev/null || true

  echo "== running fuzz_$name for ${seconds}s"
  # (-jobs > 1 sends each process's output to fuzz-<k>.log in the current directory.)
  parallel=()
  if [ "$jobs" -gt 1 ]; then parallel=(-jobs="$jobs" -workers="$jobs"); fi
  if ! "$exe" "$work" "$here/corpus/$name" -dict="$dict" -max_total_time="$seconds" ${parallel[@]+"${parallel[@]}"} \
        -timeout=10 -rss_limit_mb=2048 -malloc_limit_mb=512 -max_len=8192 \
        -artifact_prefix="$artifacts/" -print_final_stats=1; then
    echo "!! fuzz_$name failed; reproducer(s) in $artifacts/:" >&2
    ls -l "$artifacts" >&2 || true
    status=1
  else
    echo "== fuzz_$name: no findings"
  fi
done
exit $status
