#!/usr/bin/env bash
# Usage: port/baremetal/run_qemu.sh APP.elf [ARGS...]
# Runs a bare-metal Cortex-M7 program on QEMU's mps2-an500 board with semihosting (its output on
# this terminal, its exit code returned). -icount shift=0 makes the virtual clock count
# instructions (1 ns each), so the SysTick figures are deterministic. A 120 s timeout guards CI.
set -euo pipefail
elf=${1:?usage: run_qemu.sh APP.elf [ARGS...]}
shift
semi="enable=on,target=native,arg=$(basename "$elf" .elf)"
for a in "$@"; do semi+=",arg=$a"; done
exec timeout 120 qemu-system-arm -M mps2-an500 -nographic -monitor none -serial none -icount shift=0 \
  -semihosting-config "$semi" -kernel "$elf"
