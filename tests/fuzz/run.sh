#!/usr/bin/env bash
# Fuzzes both directions of the link with libFuzzer (clang-14, ASan + UBSan) for a bounded
# total time, split over the targets:
#   fuzz_protocol         frame decoder and the firmware's command handler (host -> device);
#   fuzz_firmware_safety  command sequences, clock jumps, starved heartbeats, sensor faults and
#                         a transmit path that takes few or no bytes: watchdog, safe state,
#                         current clamp, fault refusals, transmit overflow;
#   fuzz_client           the host client: FingerLink::ingest (framing, reply bookkeeping,
#                         telemetry -> report, recording) and the client's decoders
#                         (device -> host).
# Usage: bash tests/fuzz/run.sh [total seconds]   (default 90, or QDD_FUZZ_SECONDS)
#        bash tests/fuzz/run.sh --fixed           (what the test command runs)
# The first explores: a random seed, a time budget, new inputs kept in build/fuzz/corpus, so
# every run may find something new (run it while changing a decoder, a handler or a law). The
# second checks the same inputs every time: libFuzzer seed 1 and a fixed number of executions
# per target (RUNS below, about 30 s each here unloaded), from the committed seeds alone, so a
# landing never fails on an input no earlier run could have produced. An input exploration
# finds goes into tests/fuzz/corpus/<target> with the fix, and from then on --fixed runs it.
# Each target first runs its seed corpus (tests/fuzz/corpus/<target>, kept small, written by
# make_corpus.py); fuzz_firmware_safety's seeds must reach every safety path it counts. Then it
# fuzzes; new inputs go to build/fuzz/corpus/<target> (not committed), crashes to
# build/fuzz/artifacts. Prints executions and coverage (cov, ft) per target; fails on any crash.
# Per-file source coverage of the corpora afterwards: bash tests/fuzz/coverage.sh.
set -euo pipefail
cd "$(dirname "$0")/../.."
FIXED=0
if [ "${1:-}" = "--fixed" ]; then FIXED=1; shift; fi
TOTAL=${1:-${QDD_FUZZ_SECONDS:-90}}
CXX=${QDD_FUZZ_CXX:-clang++-14}
OUT=build/fuzz
mkdir -p "$OUT/artifacts"
EIGEN_INC=$(pkg-config --cflags-only-I eigen3 2>/dev/null || echo -I/usr/include/eigen3)
SAN="-std=c++17 -O1 -g -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=all"
# The portable library and the firmware app, every source of each (as the toolchain check
# compiles them), so a split or a new file needs no edit here.
LIB_SRC=$(echo cpp/lib/*.cpp)
FIRMWARE_SRC="$(echo firmware/app/*.cpp) $LIB_SRC"
TARGETS=(fuzz_protocol fuzz_firmware_safety fuzz_client)
declare -A SOURCES FLAGS MAXLEN
# The firmware side builds as the MCU does: no exceptions, no RTTI.
SOURCES[fuzz_protocol]="tests/fuzz/fuzz_protocol.cpp $FIRMWARE_SRC"
FLAGS[fuzz_protocol]="-fno-exceptions -fno-rtti -DEIGEN_NO_MALLOC -DEIGEN_NO_IO -Ifirmware/app"
MAXLEN[fuzz_protocol]=512
SOURCES[fuzz_firmware_safety]="tests/fuzz/fuzz_firmware_safety.cpp $FIRMWARE_SRC"
FLAGS[fuzz_firmware_safety]="${FLAGS[fuzz_protocol]}"
MAXLEN[fuzz_firmware_safety]=1024
# The client is host code: exceptions allowed, threads, the recorder.
# The serial client and the recorder, every source of each (cpp/src/serial is split by idea).
SERIAL_SRC="$(echo cpp/src/serial/*.cpp) $(echo cpp/src/record/*.cpp)"
SOURCES[fuzz_client]="tests/fuzz/fuzz_client.cpp $SERIAL_SRC $LIB_SRC"
FLAGS[fuzz_client]="-Icpp/src -pthread"
MAXLEN[fuzz_client]=1024
declare -A RUNS=([fuzz_protocol]=80000 [fuzz_firmware_safety]=20000 [fuzz_client]=25000)

build() {  # rebuilds when a source or header is newer than the binary
  local t=$1 bin=$OUT/$1
  if [ -x "$bin" ] && [ -z "$(find cpp/include cpp/lib cpp/src/serial cpp/src/record firmware/app \
      tests/fuzz -newer "$bin" \( -name '*.cpp' -o -name '*.hpp' -o -name run.sh \) 2>/dev/null \
      | head -1)" ]; then
    return 0
  fi
  echo "building $t"
  # shellcheck disable=SC2086
  "$CXX" $SAN ${FLAGS[$t]} -Icpp/include $EIGEN_INC ${SOURCES[$t]} -o "$bin"
}

for t in "${TARGETS[@]}"; do build "$t"; done

per=$((TOTAL / ${#TARGETS[@]}))
[ "$per" -ge 1 ] || per=1
failed=()
summary=()
for t in "${TARGETS[@]}"; do
  seeds=tests/fuzz/corpus/$t
  log=$OUT/$t.log
  # The seeds alone: none may crash, and the safety seeds must reach every counted path.
  if ! "$OUT/$t" "$seeds"/* >"$OUT/$t.seeds.log" 2>&1; then
    tail -n 40 "$OUT/$t.seeds.log"
    failed+=("$t (seed corpus)")
    continue
  fi
  reach=$(grep '^reach:' "$OUT/$t.seeds.log" | tail -n 1 || true)
  if [ -n "$reach" ]; then
    echo "$t seeds $reach"
    if grep -qE '=0( |$)' <<<"$reach"; then
      echo "FAIL: $t's seed corpus leaves a safety path unreached"
      failed+=("$t (reach)")
    fi
  fi
  if [ "$FIXED" = 1 ]; then
    # A fresh corpus directory each time: the inputs depend on the committed seeds alone.
    corpus=$OUT/fixed/$t
    rm -rf "$corpus"
    budget=(-seed=1 -runs="${RUNS[$t]}")
    echo "$t: fuzzing ${RUNS[$t]} executions from seed 1"
  else
    corpus=$OUT/corpus/$t
    budget=(-max_total_time="$per")
    echo "$t: fuzzing ${per} s"
  fi
  mkdir -p "$corpus"
  set +e
  "$OUT/$t" "$corpus" "$seeds" "${budget[@]}" -max_len="${MAXLEN[$t]}" \
    -timeout=5 -rss_limit_mb=1024 -print_final_stats=1 -print_pcs=0 \
    -artifact_prefix="$OUT/artifacts/$t-" >"$log" 2>&1
  rc=$?
  set -e
  if [ "$rc" -ne 0 ]; then
    tail -n 60 "$log"
    failed+=("$t (exit $rc)")
    continue
  fi
  execs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -n 1)
  cov=$(grep -oE 'cov: [0-9]+ ft: [0-9]+' "$log" | tail -n 1)
  reach=$(grep '^reach:' "$log" | tail -n 1 || true)
  grep -E '^stat::|DONE' "$log" || true
  [ -n "$reach" ] && echo "$reach"
  summary+=("$(printf '%-22s executions %-9s %s' "$t" "$execs" "$cov")")
done

echo
if [ "$FIXED" = 1 ]; then echo "fuzzing summary (seed 1, fixed executions):"
else echo "fuzzing summary (${per} s per target):"; fi
for line in "${summary[@]}"; do echo "  $line"; done
if [ "${#failed[@]}" -gt 0 ]; then
  echo "FAIL: ${failed[*]} (inputs in $OUT/artifacts)"
  exit 1
fi
