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
fail() { echo "FAIL: $*"; failures=$((failures + 1)); }
json_int() {  # json_int KEY FILE [N]: the N-th (default 1st) integer value of "KEY"
  grep -oE "\"$1\": [0-9]+" "$2" | sed -n "${3:-1}p" | sed 's/.*: //'
}

for cmd in "" generate run import local blob footprint; do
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

# footprint: a Robot's memory for planned capacities, text and JSON, checked against each other.
check "footprint text" 0 "${sim[@]}" footprint --slots 4 --landmarks 32 --window 100 --measurements 800
cp "$work/out" "$work/fp.txt"
for key in local_persistent protocol neighborhood_persistent graphs local_scratch neighborhood_scratch \
  persistent_bytes scratch_bytes robot_bytes "scalar"; do
  contains "footprint text" "$work/fp.txt" "$key"
done
check "footprint --json" 0 "${sim[@]}" footprint --slots 4 --landmarks 32 --window 100 --measurements 800 --json
cp "$work/out" "$work/fp.json"
for key in robot_bytes persistent_bytes scratch_bytes scalar regions local_persistent protocol neighborhood_persistent \
  graphs local_scratch neighborhood_scratch; do
  contains "footprint --json" "$work/fp.json" "\"$key\""
done
grep -qE '"scalar": "(double|float)"' "$work/fp.json" || fail "footprint --json: scalar is not \"double\" or \"float\""
robot_bytes=$(json_int robot_bytes "$work/fp.json")
if [[ "$robot_bytes" =~ ^[1-9][0-9]*$ ]]; then
  # robot_bytes = persistent + scratch; persistent holds its four regions, scratch the larger phase.
  p=$(json_int persistent_bytes "$work/fp.json") s=$(json_int scratch_bytes "$work/fp.json")
  lp=$(json_int local_persistent "$work/fp.json") pr=$(json_int protocol "$work/fp.json")
  np=$(json_int neighborhood_persistent "$work/fp.json") gr=$(json_int graphs "$work/fp.json")
  ls=$(json_int local_scratch "$work/fp.json") ns=$(json_int neighborhood_scratch "$work/fp.json")
  [ "$robot_bytes" -eq $((p + s)) ] || fail "footprint: robot_bytes $robot_bytes != persistent $p + scratch $s"
  [ "$p" -ge $((lp + pr + np + gr)) ] || fail "footprint: persistent_bytes $p < its regions' sum"
  [ "$s" -ge "$ls" ] && [ "$s" -ge "$ns" ] || fail "footprint: scratch_bytes $s < a phase's scratch"
  grep -qE "^robot_bytes +$robot_bytes " "$work/fp.txt" || fail "footprint: the text's robot_bytes is not the JSON's $robot_bytes"
else
  fail "footprint --json: robot_bytes '$robot_bytes' is not a positive integer"
fi
check "footprint, batch map, defaults" 0 "${sim[@]}" footprint --slots 2 --landmarks 16 --poses 50
# 10 measurements per pose by default, and more measurements cost more.
"${sim[@]}" footprint --slots 2 --landmarks 16 --poses 50 --json >"$work/fp_default.json"
"${sim[@]}" footprint --slots 2 --landmarks 16 --poses 50 --measurements 500 --json >"$work/fp_500.json"
"${sim[@]}" footprint --slots 2 --landmarks 16 --poses 50 --measurements 900 --json >"$work/fp_900.json"
[ "$(json_int robot_bytes "$work/fp_default.json")" = "$(json_int robot_bytes "$work/fp_500.json")" ] ||
  fail "footprint: the default --measurements is not 10 per pose"
[ "$(json_int robot_bytes "$work/fp_900.json")" -gt "$(json_int robot_bytes "$work/fp_500.json")" ] ||
  fail "footprint: 900 measurements do not cost more than 500"
check "footprint: both --window and --poses" 2 "${sim[@]}" footprint --slots 4 --landmarks 32 --window 100 --poses 100
contains "footprint both message" "$work/err" "not both"
check "footprint: neither --window nor --poses" 2 "${sim[@]}" footprint --slots 4 --landmarks 32
contains "footprint neither message" "$work/err" "--window W"
check "footprint: negative --window" 2 "${sim[@]}" footprint --slots 4 --landmarks 32 --window -5
contains "footprint negative message" "$work/err" "--window expects"
check "footprint: non-numeric --landmarks" 2 "${sim[@]}" footprint --slots 4 --landmarks many --window 100
contains "footprint non-numeric message" "$work/err" "--landmarks expects"
check "footprint: negative --measurements" 2 "${sim[@]}" footprint --slots 4 --landmarks 32 --poses 10 --measurements -1
contains "footprint negative measurements message" "$work/err" "--measurements expects"
check "footprint: no --slots" 2 "${sim[@]}" footprint --landmarks 32 --window 100
contains "footprint no slots message" "$work/err" "--slots"
check "footprint: bad --precision" 2 "${sim[@]}" footprint --slots 4 --landmarks 32 --window 100 --precision f8
check "footprint: unknown option" 2 "${sim[@]}" footprint --slots 4 --landmarks 32 --window 100 --bogus
check "footprint: refused by the library" 2 "${sim[@]}" footprint --slots 4 --landmarks 9000 --window 100
contains "footprint refused message" "$work/err" "refuses"
[ -s "$work/out" ] && fail "footprint: a refused configuration printed a footprint"

# The same capacities in a run over the radio: every robot's buffer is footprint's robot_bytes, its
# scratch peak within the planned scratch.
check "run ddf over the radio with planned capacities" 0 "${sim[@]}" run --scenario "$work/sc" --out "$work/cap" \
  --method ddf --radio range=40,mtu=200 --window 10 --landmarks 30 --measurements 150
check "footprint for the run's capacities" 0 "${sim[@]}" footprint --slots 2 --landmarks 30 --window 10 \
  --measurements 150 --mtu 200 --json
planned=$(json_int robot_bytes "$work/out")
planned_scratch=$(json_int scratch_bytes "$work/out")
for r in 1 2; do
  got=$(json_int buffer_bytes "$work/cap/metrics.json" $r)
  [ "$got" = "$planned" ] || fail "robot $((r - 1)): metrics buffer_bytes '$got' != footprint robot_bytes '$planned'"
  peak=$(json_int scratch_high_water "$work/cap/metrics.json" $r)
  [[ "$peak" =~ ^[1-9][0-9]*$ ]] && [ "$peak" -le "$planned_scratch" ] ||
    fail "robot $((r - 1)): scratch_high_water '$peak' not in (0, $planned_scratch]"
done
check "run: both --window and --poses" 2 "${sim[@]}" run --scenario "$work/sc" --out "$work/o" --window 10 --poses 10
check "run: bad --landmarks" 2 "${sim[@]}" run --scenario "$work/sc" --out "$work/o" --landmarks 0

# Fewer landmarks than a robot sees: that robot stops with the capacity named, the other goes on;
# the run exits 1 (a robot failed) after writing everything.
count0=$(grep '^BR' "$work/sc/robot_0.g2o" | awk '{print $3}' | sort -u | wc -l)
count1=$(grep '^BR' "$work/sc/robot_1.g2o" | awk '{print $3}' | sort -u | wc -l)
if [ "$count0" -ge "$count1" ]; then victim=0 other=1 L=$((count0 - 1)); else victim=1 other=0 L=$((count1 - 1)); fi
if [ "$L" -ge "$(( victim == 0 ? count1 : count0 ))" ]; then
  for mode in direct radio; do
    extra=(); [ $mode = radio ] && extra=(--radio range=40)
    check "run ($mode) with --landmarks $L below robot $victim's landmarks" 1 "${sim[@]}" run --scenario "$work/sc" \
      --out "$work/lm_$mode" --method ddf --landmarks $L "${extra[@]}"
    contains "capacity named in the output ($mode)" "$work/out" "robot $victim: capacity exceeded: max_landmarks = $L (landmark $((L + 1)) of this robot at step"
    grep "\"id\": $victim," "$work/lm_$mode/metrics.json" >"$work/victim.json"
    contains "metrics: the stopped robot ($mode)" "$work/victim.json" '"status": "capacity_exceeded"'
    contains "metrics: the stopped robot ($mode)" "$work/victim.json" '"exceeded_capacity": "max_landmarks"'
    contains "metrics: the stopped robot ($mode)" "$work/victim.json" "capacity exceeded: max_landmarks = $L"
    grep "\"id\": $other," "$work/lm_$mode/metrics.json" >"$work/other.json"
    contains "metrics: the other robot goes on ($mode)" "$work/other.json" '"status": "ok"'
    grep -q "out_of_memory" "$work/lm_$mode/metrics.json" && fail "run ($mode): out_of_memory in metrics.json"
  done
else
  fail "the scenario's robots see the same number of landmarks: no --landmarks stops just one"
fi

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
