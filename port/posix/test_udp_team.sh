#!/usr/bin/env bash
# Usage: port/posix/test_udp_team.sh BUILD_DIR [WORK_DIR]
# Three ddfsam_node processes on this machine, one per robot of a generated 3-robot x 30-pose
# scenario, share over UDP (loopback broadcast 127.255.255.255 by default; DDFSAM_UDP_ADDR=
# 239.255.77.1 DDFSAM_UDP_IFACE=127.0.0.1 for loopback multicast); passes when every node ends
# with its neighbourhood map fusing all 3 condensed graphs.
# BUILD_DIR is a host build configured with -DDDFSAM_BUILD_PORT=ON and the sim (ddfsam_sim,
# ddfsam_node built). Exit 0 on success, 1 on failure; exit 0 with "SKIPPED: ..." only when this
# machine does not let the nodes use UDP (socket, bind or a loopback self-test fails).
set -euo pipefail
build=${1:?usage: test_udp_team.sh BUILD_DIR [WORK_DIR]}
work=${2:-$(mktemp -d /tmp/ddfsam-udp-team.XXXXXX)}
sim=$build/sim_host/ddfsam_sim
node=$build/port/posix/ddfsam_node
addr=${DDFSAM_UDP_ADDR:-127.255.255.255}
iface=${DDFSAM_UDP_IFACE:-}
# A port of our own per run (unless given), so parallel runs on one machine do not mix.
port=${DDFSAM_UDP_PORT:-$((40000 + ($$ % 20000)))}
robots=3
for exe in "$sim" "$node"; do
  [ -x "$exe" ] || { echo "test_udp_team: $exe not built (configure with -DDDFSAM_BUILD_PORT=ON)" >&2; exit 1; }
done
udp_args=(--addr "$addr" --port "$port")
[ -n "$iface" ] && udp_args+=(--iface "$iface")

rc=0
"$node" --udp-selftest "${udp_args[@]}" >"$work/selftest.log" 2>&1 || rc=$?
if [ "$rc" -eq 77 ]; then
  echo "SKIPPED: UDP is not usable here ($(tail -n 1 "$work/selftest.log"))"
  exit 0
elif [ "$rc" -ne 0 ]; then
  cat "$work/selftest.log" >&2
  exit 1
fi

"$sim" generate --out "$work/scenario" --robots "$robots" --poses 30 --seed 3 >/dev/null
pids=()
for r in $(seq 0 $((robots - 1))); do
  "$node" --scenario "$work/scenario" --robot "$r" "${udp_args[@]}" --expect-graphs "$robots" \
          --step-ms 20 --timeout-s 20 --map-out "$work/map_node$r.txt" >"$work/node$r.log" 2>&1 &
  pids+=($!)
done
failed=0
for r in "${!pids[@]}"; do
  node_rc=0
  wait "${pids[$r]}" || node_rc=$?
  cat "$work/node$r.log"
  if [ "$node_rc" -eq 77 ]; then
    echo "SKIPPED: UDP is not usable here (node $r could not open its socket)"
    exit 0
  fi
  if [ "$node_rc" -ne 0 ] || ! grep -q "graphs_fused $robots/" "$work/node$r.log"; then
    echo "test_udp_team: node $r did not fuse $robots graphs (exit $node_rc)" >&2
    failed=1
  fi
done
if [ "$failed" -ne 0 ]; then
  echo "test_udp_team: FAILED (logs in $work)"
  exit 1
fi
echo "test_udp_team: PASS: $robots nodes over UDP $addr:$port, each fused $robots graphs (logs in $work)"
