#!/usr/bin/env bash
# The HIL suite against the ESP32 layer (the code a user flashes) instead of the virtual hand's
# firmware/app: builds and starts the two virtual ESP32 fingers (virtual_esp32.cpp, in the
# build/esp32-host/ tree that run.sh configures: run it first), waits for their ports, runs
# pytest --qddhand=LEFT,RIGHT on tests/hil (or the arguments given), and stops the fingers.
# Not part of tests/run_all.sh.
# Usage: bash firmware/esp32/host/hil.sh [pytest args]      PYTHON=path/to/python (default python3)
#        NVS_DIR=dir: each finger's flash in dir/left.nvs, dir/right.nvs, kept between runs (a
#        calibration stored in one run is used at the next boot); default: empty at each start.
set -euo pipefail
HERE=$(cd "$(dirname "$0")" && pwd)
ROOT=$(cd "$HERE/../../.." && pwd)
OUT=${QDD_ESP32_HOST_OUT:-$ROOT/build/esp32-host}
PYTHON=${PYTHON:-python3}
[ -f "$OUT/CMakeCache.txt" ] || { echo "hil.sh: run firmware/esp32/host/run.sh first" >&2; exit 1; }
cmake --build "$OUT" --target esp32-virtual-finger-left esp32-virtual-finger-right -j 2 >/dev/null
LOGS=$(mktemp -d)
nvs() { if [ -n "${NVS_DIR:-}" ]; then mkdir -p "$NVS_DIR"; echo --nvs "$NVS_DIR/$1.nvs"; fi; }
# shellcheck disable=SC2046  # nvs() gives two words or none
"$OUT/esp32-virtual-finger-left" $(nvs left) >"$LOGS/left.log" 2>&1 &
LEFT=$!
# shellcheck disable=SC2046
"$OUT/esp32-virtual-finger-right" $(nvs right) >"$LOGS/right.log" 2>&1 &
RIGHT=$!
trap 'kill $LEFT $RIGHT 2>/dev/null || true; wait $LEFT $RIGHT 2>/dev/null || true' EXIT
for _ in $(seq 100); do
  grep -q '^PORT ' "$LOGS/left.log" && grep -q '^PORT ' "$LOGS/right.log" && break
  sleep 0.1
done
PL=$(sed -n 's/^PORT //p' "$LOGS/left.log"); PR=$(sed -n 's/^PORT //p' "$LOGS/right.log")
grep -h '^BOOT' "$LOGS/left.log" "$LOGS/right.log"
[ -n "$PL" ] && [ -n "$PR" ] || { cat "$LOGS"/*.log; exit 1; }
cd "$ROOT"
if [ $# -eq 0 ]; then set -- tests/hil; fi
# Bounded as a whole, each test also by pytest-timeout (pyproject.toml): HIL_LIMIT s is 25 times
# the suite's 24 s here (load average 10); a hang fails it, named, with the fingers' logs.
# --foreground: pytest keeps the terminal, so a Ctrl-C reaches it (the fingers are ours to stop).
HIL_LIMIT=${QDD_HIL_LIMIT:-600}
rc=0
timeout --foreground --kill-after=20 "$HIL_LIMIT" "$PYTHON" -m pytest -q --qddhand="$PL,$PR" "$@" || rc=$?
if [ $rc -eq 124 ] || [ $rc -eq 137 ]; then
  echo "FAIL: the HIL suite against the virtual ESP32 fingers did not finish within $HIL_LIMIT s (a hang?)"
fi
if [ $rc -ne 0 ]; then
  echo "---- left finger log"; cat "$LOGS/left.log"; echo "---- right finger log"; cat "$LOGS/right.log"
fi
exit $rc
