#!/usr/bin/env bash
# End-to-end checks of the ddfsam_sim command line (run by CTest): every command's --help, a
# generate + run round trip with the files and metrics.json keys users' scripts rely on, and bad
# input that must exit 2 with a message naming the file and line.
#   tests/cli/cli_end_to_end.sh [EMULATOR ARGS...] PATH/TO/ddfsam_sim
# (a cross build passes its emulator, e.g. qemu-arm -L /usr/arm-linux-gnueabihf, first)
set -u
[ $# -ge 1 ] || { echo "usage: cli_end_to_end.sh [EMULATOR ARGS...] PATH/TO/ddfsam_sim" >&2; exit 2; }
sim=("$@")
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
failures=0
check() {  # check DESCRIPTION EXPECTED_EXIT COMMAND...
  local what=$1 want=$2
  shift 2
  "$@" >"$work/out" 2>"$work/err"
  local got=$?
  if [ "$got" -ne "$want" ]; then
    echo "FAIL: $what: exit $got, expected $want"; sed 's/^/  | /' "$work/err" | head -5
    failures=$((failures + 1))
  fi
}
contains() {  # contains DESCRIPTION FILE TEXT
  if ! grep -qF -- "$3" "$2"; then
    echo "FAIL: $1: '$3' not in $(basename "$2")"; failures=$((failures + 1))
  fi
}

for cmd in "" generate run import local blob; do
  check "ddfsam_sim $cmd --help" 0 "${sim[@]}" $cmd --help
done

check "generate" 0 "${sim[@]}" generate --out "$work/sc" --robots 2 --poses 30 --landmarks 40 --field-half-size 25 --seed 3
for f in robot_0.g2o robot_1.g2o truth.txt frames_init.txt; do
  [ -s "$work/sc/$f" ] || { echo "FAIL: generate did not write $f"; failures=$((failures + 1)); }
done
check "generate again, same seed" 0 "${sim[@]}" generate --out "$work/sc2" --robots 2 --poses 30 --landmarks 40 --field-half-size 25 --seed 3
cmp -s "$work/sc/robot_1.g2o" "$work/sc2/robot_1.g2o" || { echo "FAIL: same seed, different files"; failures=$((failures + 1)); }

check "run naive" 0 "${sim[@]}" run --scenario "$work/sc" --out "$work/out1" --method naive
for key in '"scenario"' '"robots": 2' '"naive"' '"total_ms"' '"iterations"' '"final_cost"' '"landmark_error_aligned"'; do
  contains "metrics.json" "$work/out1/metrics.json" "$key"
done
grep -qE '^LANDMARK [0-9]+ ' "$work/out1/map_naive.txt" || { echo "FAIL: map_naive.txt has no LANDMARK lines"; failures=$((failures + 1)); }
contains "report.svg" "$work/out1/report.svg" "<svg"
check "run with Huber" 0 "${sim[@]}" run --scenario "$work/sc" --out "$work/out2" --method naive --robust huber:1.345

# DDF: every robot's neighbourhood map in its own frame, and the per-robot metrics keys.
check "run ddf" 0 "${sim[@]}" run --scenario "$work/sc" --out "$work/out3" --method ddf
for r in 0 1; do
  grep -qE '^LANDMARK [0-9]+ ' "$work/out3/map_ddf_robot$r.txt" || { echo "FAIL: map_ddf_robot$r.txt has no LANDMARK lines"; failures=$((failures + 1)); }
done
for key in '"ddf"' '"robots": [' '"id": 1' '"local_ms"' '"condense_ms"' '"neighborhood_ms"' '"blob_bytes"' '"landmarks"' '"landmark_error_aligned"'; do
  contains "metrics.json (ddf)" "$work/out3/metrics.json" "$key"
done
check "run all, f32 blobs, frames from frames_init" 0 "${sim[@]}" run --scenario "$work/sc" --out "$work/out4" --precision f32 --frames init
contains "metrics.json (all)" "$work/out4/metrics.json" '"naive"'
contains "metrics.json (all)" "$work/out4/metrics.json" '"ddf"'
# The team over the simulated radio: per-robot bytes and slots, bytes on the air.
check "run ddf over the radio" 0 "${sim[@]}" run --scenario "$work/sc" --out "$work/out5" --method ddf \
  --radio range=40,bw=4000,mtu=200,loss=0.1,latency=0.02 --share-every 5 --slots 2 --kill 1@20 --rejoin 1@25 --seed 4
for key in '"bytes_total"' '"bytes_sent"' '"bytes_received"' '"messages_dropped"' '"slots_held"' '"killed_at_step": 20' '"rejoined_at_step": 25'; do
  contains "metrics.json (radio)" "$work/out5/metrics.json" "$key"
done
check "run all over the radio" 0 "${sim[@]}" run --scenario "$work/sc" --out "$work/out6" --radio range=40,bw=8000 --share-every 10
contains "metrics.json (naive over radio)" "$work/out6/metrics.json" '"records_held"'
[ "$(grep -c '"bytes_total"' "$work/out6/metrics.json")" -eq 2 ] || { echo "FAIL: bytes_total for both methods"; failures=$((failures + 1)); }
check "bad --radio" 2 "${sim[@]}" run --scenario "$work/sc" --out "$work/o" --radio range=-1
check "bad --radio key" 2 "${sim[@]}" run --scenario "$work/sc" --out "$work/o" --radio power=3
check "bad --kill" 2 "${sim[@]}" run --scenario "$work/sc" --out "$work/o" --radio range=30 --kill 1-20
check "--kill without --radio" 2 "${sim[@]}" run --scenario "$work/sc" --out "$work/o" --kill 1@20
check "bad --precision" 2 "${sim[@]}" run --scenario "$work/sc" --out "$work/o" --precision f8
check "bad --frames" 2 "${sim[@]}" run --scenario "$work/sc" --out "$work/o" --frames guess

# Blobs: encode each precision, inspect them; a damaged or foreign file is rejected with exit 2.
for p in f32 f16 q16; do
  check "blob encode $p" 0 "${sim[@]}" blob encode --scenario "$work/sc" --robot 1 --out "$work/r1_$p.blob" --precision $p
  check "blob inspect $p" 0 "${sim[@]}" blob inspect "$work/r1_$p.blob"
  contains "blob inspect output" "$work/out" "precision    $p"
done
head -c 40 "$work/r1_q16.blob" >"$work/truncated.blob"
check "blob inspect truncated" 2 "${sim[@]}" blob inspect "$work/truncated.blob"
contains "truncated blob message" "$work/err" "truncated"
cp "$work/r1_f16.blob" "$work/flipped.blob"
printf '\125' | dd of="$work/flipped.blob" bs=1 seek=60 conv=notrunc 2>/dev/null
check "blob inspect flipped byte" 2 "${sim[@]}" blob inspect "$work/flipped.blob"
check "blob inspect foreign file" 2 "${sim[@]}" blob inspect "$work/sc/truth.txt"
check "blob inspect missing file" 2 "${sim[@]}" blob inspect "$work/nowhere.blob"
check "blob encode bad precision" 2 "${sim[@]}" blob encode --scenario "$work/sc" --robot 0 --out "$work/x.blob" --precision f8
check "blob encode no such robot" 2 "${sim[@]}" blob encode --scenario "$work/sc" --robot 9 --out "$work/x.blob"

# Bad input: exit 2, and say what is wrong.
check "unknown command" 2 "${sim[@]}" frobnicate
check "unknown option" 2 "${sim[@]}" run --scenario "$work/sc" --out "$work/o" --bogus 1
check "run without --out" 2 "${sim[@]}" run --scenario "$work/sc"
check "bad --robust" 2 "${sim[@]}" run --scenario "$work/sc" --out "$work/o" --robust huber:-1
check "bad --method" 2 "${sim[@]}" run --scenario "$work/sc" --out "$work/o" --method magic
check "generate bad number" 2 "${sim[@]}" generate --out "$work/x" --poses many
check "missing scenario dir" 2 "${sim[@]}" run --scenario "$work/nowhere" --out "$work/o"
cp -r "$work/sc" "$work/bad"
printf 'EDGE_SE2 0 1 1.0 0.0\n' >>"$work/bad/robot_1.g2o"
check "malformed scenario line" 2 "${sim[@]}" run --scenario "$work/bad" --out "$work/o"
contains "malformed line message" "$work/err" "robot_1.g2o:"
check "import unknown format" 2 "${sim[@]}" import gpx "$work/sc" --out "$work/o"
check "import missing folder" 2 "${sim[@]}" import mrclam "$work/nowhere" --out "$work/o"

if [ "$failures" -eq 0 ]; then echo "cli_end_to_end: all checks passed"; else echo "cli_end_to_end: $failures failed"; fi
[ "$failures" -eq 0 ]
