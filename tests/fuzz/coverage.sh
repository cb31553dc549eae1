#!/usr/bin/env bash
# Source coverage of the fuzz corpora: what the seeds (tests/fuzz/corpus/<target>) and the
# inputs run.sh found (build/fuzz/corpus/<target>) execute of the code under test, per file
# (llvm-cov: regions, functions, lines, branches). Run run.sh first for the found inputs.
# Usage: bash tests/fuzz/coverage.sh [--show FILE]   (--show prints FILE's unexecuted lines)
set -euo pipefail
cd "$(dirname "$0")/../.."
CXX=${QDD_FUZZ_CXX:-clang++-14}
PROFDATA=${QDD_LLVM_PROFDATA:-llvm-profdata-14}
COV=${QDD_LLVM_COV:-llvm-cov-14}
OUT=build/fuzz/coverage
mkdir -p "$OUT"
EIGEN_INC=$(pkg-config --cflags-only-I eigen3 2>/dev/null || echo -I/usr/include/eigen3)
FLAGS="-std=c++17 -O0 -g -fsanitize=fuzzer -fprofile-instr-generate -fcoverage-mapping -Icpp/include $EIGEN_INC"
LIB=$(echo cpp/lib/*.cpp)
FIRMWARE="$(echo firmware/app/*.cpp) $LIB"
# The link protocol's sources (framing, message table, telemetry), for the reports.
PROTOCOL="cpp/lib/framing.cpp cpp/lib/messages.cpp cpp/lib/telemetry.cpp"
declare -A SOURCES EXTRA REPORT
SOURCES[fuzz_protocol]="tests/fuzz/fuzz_protocol.cpp $FIRMWARE"
SOURCES[fuzz_firmware_safety]="tests/fuzz/fuzz_firmware_safety.cpp $FIRMWARE"
EXTRA[fuzz_protocol]="-fno-exceptions -fno-rtti -Ifirmware/app"
EXTRA[fuzz_firmware_safety]="${EXTRA[fuzz_protocol]}"
REPORT[fuzz_protocol]="firmware/app/finger_app.cpp firmware/app/finger_server.cpp $PROTOCOL"
REPORT[fuzz_firmware_safety]="firmware/app/finger_app.cpp firmware/app/finger_server.cpp $PROTOCOL cpp/include/qdd/controller.hpp cpp/include/qdd/trajectory.hpp"
SERIAL="$(echo cpp/src/serial/*.cpp)"
SOURCES[fuzz_client]="tests/fuzz/fuzz_client.cpp $SERIAL $(echo cpp/src/record/*.cpp) $LIB"
EXTRA[fuzz_client]="-Icpp/src -pthread"
REPORT[fuzz_client]="$SERIAL $PROTOCOL"
show=${2:-}
for t in fuzz_protocol fuzz_firmware_safety fuzz_client; do
  bin=$OUT/$t
  # shellcheck disable=SC2086
  "$CXX" $FLAGS ${EXTRA[$t]} ${SOURCES[$t]} -o "$bin"
  dirs=("tests/fuzz/corpus/$t")
  [ -d "build/fuzz/corpus/$t" ] && dirs+=("build/fuzz/corpus/$t")
  rm -f "$OUT/$t".prof*
  n=$(find "${dirs[@]}" -type f | wc -l)
  # -runs=0: execute the corpus once, no mutation.
  LLVM_PROFILE_FILE="$OUT/$t.profraw" "$bin" -runs=0 "${dirs[@]}" >"$OUT/$t.log" 2>&1
  "$PROFDATA" merge -sparse "$OUT/$t.profraw" -o "$OUT/$t.profdata"
  echo "== $t: $n corpus inputs"
  # shellcheck disable=SC2086
  "$COV" report "$bin" -instr-profile="$OUT/$t.profdata" ${REPORT[$t]} | sed 's/^/  /'
  if [ "${1:-}" = "--show" ] && [ -n "$show" ] && grep -qw "$show" <<<"${REPORT[$t]}"; then
    "$COV" show "$bin" -instr-profile="$OUT/$t.profdata" "$show" -show-line-counts \
      | grep -E '^ +[0-9]+\| +0\|' || true
  fi
done
