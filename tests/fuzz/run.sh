#!/usr/bin/env bash
# Fuzzes the protocol's frame decoder and the firmware's command handler with libFuzzer
# (clang-14, ASan + UBSan) for a bounded time. Usage: bash tests/fuzz/run.sh [seconds]
# The seed corpus lives in tests/fuzz/corpus (kept small, in the repo); new inputs go to
# build/fuzz/corpus, which is not committed.
set -euo pipefail
cd "$(dirname "$0")/../.."
SECONDS_TOTAL=${1:-${QDD_FUZZ_SECONDS:-45}}
CXX=${QDD_FUZZ_CXX:-clang++-14}
OUT=build/fuzz
mkdir -p "$OUT/corpus"
EIGEN_INC=$(pkg-config --cflags-only-I eigen3 2>/dev/null || echo -I/usr/include/eigen3)
# shellcheck disable=SC2086
"$CXX" -std=c++17 -O1 -g -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=all \
  -fno-exceptions -fno-rtti -DEIGEN_NO_MALLOC -DEIGEN_NO_IO \
  -Icpp/include -Ifirmware/app $EIGEN_INC \
  tests/fuzz/fuzz_protocol.cpp firmware/app/finger_app.cpp cpp/lib/protocol.cpp \
  cpp/lib/trajectory.cpp -o "$OUT/fuzz_protocol"
echo "fuzz_protocol: ${SECONDS_TOTAL} s"
"$OUT/fuzz_protocol" "$OUT/corpus" tests/fuzz/corpus -max_total_time="$SECONDS_TOTAL" \
  -max_len=512 -timeout=5 -rss_limit_mb=1024 -print_final_stats=1 2>&1 | tail -n 15
