#!/usr/bin/env bash
# Every check of the project, as CI runs it: system packages, the Python package, the C++ tests
# (plain and under ASan+UBSan), the strict and cross-compiled core, fuzzing, and pytest.
# Usage: bash tests/run_all.sh        (from the repository root; needs root or sudo for apt)
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT=$PWD
JOBS=${JOBS:-$(nproc)}
VENV=${QDD_VENV:-$ROOT/.venv}
step() { printf '\n==== %s ====\n' "$*"; }

step "system packages"
APT_PACKAGES="libgtest-dev libeigen3-dev libbenchmark-dev gcc-arm-none-eabi libnewlib-arm-none-eabi clang-14 libclang-rt-14-dev"
missing=$(for p in $APT_PACKAGES; do dpkg -s "$p" >/dev/null 2>&1 || echo "$p"; done)
if [ -n "$missing" ]; then
  SUDO=""; [ "$(id -u)" = 0 ] || SUDO=sudo
  $SUDO apt-get update -qq
  # shellcheck disable=SC2086
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq $missing >/dev/null
fi
echo "ok: $APT_PACKAGES"

step "python package (pip install into $VENV)"
[ -x "$VENV/bin/python" ] || python3 -m venv "$VENV"
"$VENV/bin/python" -m pip install -q --upgrade pip
"$VENV/bin/python" -m pip install -q ".[test]"
"$VENV/bin/python" -c "import qddhand; print('qddhand', qddhand.__version__)"

step "C++ tests (GoogleTest, ctest)"
cmake -S . -B build/tests -DCMAKE_BUILD_TYPE=RelWithDebInfo -DQDD_BUILD_TESTS=ON -DQDD_BUILD_BENCH=ON >/dev/null
cmake --build build/tests -j "$JOBS"
ctest --test-dir build/tests --output-on-failure -j "$JOBS"

step "C++ tests under AddressSanitizer + UndefinedBehaviorSanitizer"
cmake -S . -B build/asan -DCMAKE_BUILD_TYPE=Debug -DQDD_BUILD_TESTS=ON -DQDD_SANITIZE=ON >/dev/null
cmake --build build/asan -j "$JOBS"
ASAN_OPTIONS=detect_leaks=1 UBSAN_OPTIONS=print_stacktrace=1 \
  ctest --test-dir build/asan --output-on-failure -j "$JOBS"

step "bare-metal cross-compile of the core and firmware app (Cortex-M4F)"
bash firmware/toolchain/check.sh

if [ -x tests/fuzz/run.sh ]; then
  step "fuzzing (bounded time)"
  bash tests/fuzz/run.sh
fi

step "pytest"
"$VENV/bin/python" -m pytest -q
