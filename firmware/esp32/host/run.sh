#!/usr/bin/env bash
# The ESP32 layer on the host with SimpleFOC (tests/run_all.sh runs this): compiles
# firmware/esp32/src against SimpleFOC 2.4.0 and ArduinoEigen 0.3.2 (unmodified, found through
# QDD_THIRD_PARTY or ../shared/third_party beside the repository) with the project's stub
# Arduino/SPI headers, links the host board model and the simulated plant, and runs the boot,
# calibration, alignment, impedance hold and fault scenarios (host_main.cpp). Skips (exit 0)
# when the sources are not there, as on a user's clone, where PlatformIO fetches them instead.
# Usage: bash firmware/esp32/host/run.sh          (from anywhere; output in build/esp32-host/)
set -euo pipefail
HERE=$(cd "$(dirname "$0")" && pwd)
ROOT=$(cd "$HERE/../../.." && pwd)
OUT=${QDD_ESP32_HOST_OUT:-$ROOT/build/esp32-host}
JOBS=${JOBS:-2}
[ "$JOBS" -gt 2 ] && JOBS=2  # a shared 2-core machine

TP=${QDD_THIRD_PARTY:-}
if [ -z "$TP" ] && [ -d "$ROOT/../shared/third_party" ]; then
  TP=$(cd "$ROOT/../shared/third_party" && pwd)
fi
if [ -z "$TP" ] || [ ! -f "$TP/Arduino-FOC-2.4.0/src/SimpleFOC.h" ] \
   || [ ! -f "$TP/ArduinoEigen-0.3.2/ArduinoEigenDense.h" ]; then
  echo "SKIP: SimpleFOC 2.4.0 / ArduinoEigen 0.3.2 sources not found (set QDD_THIRD_PARTY to the"
  echo "      folder holding Arduino-FOC-2.4.0/ and ArduinoEigen-0.3.2/, or place them in"
  echo "      ../shared/third_party beside the repository)"
  exit 0
fi
echo "third-party sources: $TP"
t0=$SECONDS
cmake -S "$HERE" -B "$OUT" -DCMAKE_BUILD_TYPE=Release -DQDD_THIRD_PARTY="$TP" >"$OUT.configure.log" 2>&1 \
  || { cat "$OUT.configure.log"; exit 1; }
# The check, and the two virtual ESP32 fingers (hil.sh and tests/python/calibration/test_esp32_nvs.py).
cmake --build "$OUT" --target esp32_host_check esp32-virtual-finger-left esp32-virtual-finger-right \
  -j "$JOBS" >"$OUT.build.log" 2>&1 \
  || { grep -E "error|warning" "$OUT.build.log" | head -40; tail -20 "$OUT.build.log"; exit 1; }
if grep -E "warning:" "$OUT.build.log" >/dev/null; then
  echo "FAIL: warnings in the build:"; grep -E "warning:" "$OUT.build.log" | head -20; exit 1
fi
echo "built in $((SECONDS - t0)) s"
# Each scenario is bounded: a hung one fails, named, instead of holding the test command.
# SCENARIO_LIMIT s is far above any scenario's time: all fifteen take about 1 s here.
SCENARIO_LIMIT=${QDD_ESP32_SCENARIO_LIMIT:-120}
scenario() {
  local rc=0
  timeout --foreground --kill-after=10 "$SCENARIO_LIMIT" "$OUT/esp32_host_check" "$@" || rc=$?
  if [ "$rc" -eq 124 ] || [ "$rc" -eq 137 ]; then
    echo "FAIL: ESP32 host check scenario '$1' did not finish within $SCENARIO_LIMIT s (a hang?)"
  fi
  return "$rc"
}
t1=$SECONDS
for name in boot_hold reversed dead_amplifiers locked_rotor nfault hang overrun register duty_cap alignment; do
  scenario "$name"
done
# One board, three power-ups: its flash (NVS) is a file that outlives each process.
for name in calibrate_store stored_boot remounted remounted_180 corrupt_store; do
  scenario "$name" "$OUT/nvs.bin"
done
echo "scenarios ran in $((SECONDS - t1)) s; whole step $((SECONDS - t0)) s"
