#!/usr/bin/env bash
# Every check of the project, as CI runs it: system packages; the Python package as a user gets
# it (pip install . on a bare machine, a wheel and an sdist, the wheel installed offline); the
# C++ tests (plain and under ASan+UBSan), the strict and cross-compiled core, fuzzing, and pytest.
# Usage: bash tests/run_all.sh        (from the repository root; needs root or sudo for apt)
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT=$PWD
JOBS=${JOBS:-$(nproc)}
VENV=${QDD_VENV:-$ROOT/.venv}
step() { printf '\n==== %s ====\n' "$*"; }
# bounded SECONDS NAME CMD...: runs CMD; if it has not finished after SECONDS it is stopped
# (SIGTERM, SIGKILL 20 s later, its children too) and the step fails naming NAME, so that a hang
# costs a bounded time wherever the command runs. Each bound is several times the step's
# measured duration (comments at the calls). timeout(1) runs CMD in a process group of its own,
# which a terminal's Ctrl-C does not reach: the trap forwards it (where SIGINT was inherited
# ignored, as in a background job, bash installs no trap and there is no Ctrl-C to forward).
bounded() {
  local limit=$1 name=$2 pid rc=0
  shift 2
  timeout --kill-after=20 "$limit" "$@" &
  pid=$!
  trap 'kill -INT "$pid" 2>/dev/null || true' INT
  while :; do
    rc=0
    wait "$pid" || rc=$?
    kill -0 "$pid" 2>/dev/null || break  # still running: wait was interrupted by the trap
  done
  trap - INT
  if [ "$rc" -eq 124 ] || [ "$rc" -eq 137 ]; then
    echo "FAIL: step '$name' did not finish within $limit s (stopped; a hang?)"
  fi
  return "$rc"
}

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

# The package as a new user gets it. CMake must not see the system's Eigen (libeigen3-dev is
# installed above for the C++ test builds): Eigen has to come from the PyPI build requirement.
HIDE_SYSTEM_EIGEN="-DCMAKE_IGNORE_PATH=/usr/share/eigen3/cmake;/usr/lib/cmake/eigen3;/usr/include/eigen3"
VERSION=$(sed -n 's/^version = "\(.*\)"$/\1/p' pyproject.toml)
# Offline: in a network namespace of its own where the kernel allows one, else pip's --no-index.
offline() { if unshare -n true 2>/dev/null; then unshare -n "$@"; else "$@"; fi; }

step "bare machine: pip install . into a fresh venv, the system's Eigen hidden from CMake"
BARE=$ROOT/build/bare
rm -rf "$BARE" && mkdir -p "$BARE"
if cmake -S . -B "$BARE/hidden-check" -DQDD_EIGEN=system -DQDD_BUILD_HOST=OFF \
     "$HIDE_SYSTEM_EIGEN" >/dev/null 2>&1; then
  echo "FAIL: $HIDE_SYSTEM_EIGEN does not hide the system's Eigen from CMake"; exit 1
fi
python3 -m venv "$BARE/venv"
t0=$SECONDS
CMAKE_ARGS="$HIDE_SYSTEM_EIGEN" "$BARE/venv/bin/pip" install -q \
  --config-settings=build-dir="$BARE/cmake" .
echo "pip install . took $((SECONDS - t0)) s (C++ core built from scratch)"
grep '^Eigen3_DIR:' "$BARE/cmake/CMakeCache.txt"
grep -q '^Eigen3_DIR:.*cmeel\.prefix' "$BARE/cmake/CMakeCache.txt" \
  || { echo "FAIL: Eigen did not come from the cmeel-eigen build requirement"; exit 1; }
(cd "$BARE" && venv/bin/qddhand demo --plot grasp.png)
test -s "$BARE/grasp.png"

step "wheel and sdist (python -m build), the wheel installed offline into a fresh venv"
[ -x "$VENV/bin/python" ] || python3 -m venv "$VENV"
"$VENV/bin/python" -m pip install -q --upgrade pip build
DIST=$ROOT/build/dist
rm -rf "$DIST"
# The sdist first, then the wheel from the unpacked sdist: a file the build needs but the sdist
# lacks fails here.
CMAKE_ARGS="$HIDE_SYSTEM_EIGEN" "$VENV/bin/python" -m build --outdir "$DIST" . >"$DIST.log" 2>&1 \
  || { tail -40 "$DIST.log"; exit 1; }
SDIST=$(ls "$DIST"/qddhand-"$VERSION".tar.gz)
WHEEL=$(ls "$DIST"/qddhand-"$VERSION"-*.whl)
tar tzf "$SDIST" >"$DIST/sdist.txt"
for f in pyproject.toml CMakeLists.txt README.md LICENSE cmake/FindEigenAnywhere.cmake \
         cmake/mujoco_pin.py cpp/include/qdd/controller.hpp cpp/bindings/module.cpp \
         firmware/CMakeLists.txt firmware/app firmware/host python/qddhand/__init__.py \
         docs/hand.md; do
  grep -q "^qddhand-$VERSION/$f" "$DIST/sdist.txt" || { echo "FAIL: sdist lacks $f"; exit 1; }
done
if grep -E "^qddhand-$VERSION/(build|\.venv[^/]*|\.ci)/" "$DIST/sdist.txt"; then
  echo "FAIL: the sdist holds build outputs or CI files"; exit 1
fi
echo "sdist $(basename "$SDIST"): $(du -k "$SDIST" | cut -f1) KiB; wheel $(basename "$WHEEL"): $(du -k "$WHEEL" | cut -f1) KiB"
# The wheelhouse: the wheel and its runtime dependencies, fetched now while online.
WHEELHOUSE=$ROOT/build/wheelhouse
mkdir -p "$WHEELHOUSE" && rm -f "$WHEELHOUSE"/qddhand-*.whl
"$VENV/bin/pip" wheel -q --wheel-dir "$WHEELHOUSE" "$WHEEL"
OFFLINE=$ROOT/build/offline
rm -rf "$OFFLINE" && python3 -m venv "$OFFLINE/venv"
offline "$OFFLINE/venv/bin/pip" install -q --no-index --find-links "$WHEELHOUSE" qddhand
got=$(cd "$OFFLINE" && offline venv/bin/qddhand --version)
[ "$got" = "qddhand $VERSION" ] || { echo "FAIL: qddhand --version says '$got'"; exit 1; }
echo "$got"
(cd "$OFFLINE" && offline venv/bin/qddhand demo --plot grasp.png)
test -s "$OFFLINE/grasp.png"

step "python package for the tests (the wheel above, into $VENV)"
"$VENV/bin/python" -m pip install -q "$WHEEL[test]"
"$VENV/bin/python" -m pip install -q --force-reinstall --no-deps "$WHEEL"
"$VENV/bin/python" -c "import qddhand; print('qddhand', qddhand.__version__)"

step "C++ tests (GoogleTest, ctest)"
cmake -S . -B build/tests -DCMAKE_BUILD_TYPE=RelWithDebInfo -DQDD_BUILD_TESTS=ON -DQDD_BUILD_BENCH=ON >/dev/null
cmake --build build/tests -j "$JOBS"
# --timeout: per test. The slowest of the 225 takes 0.8 s here (2.8 s in all, load average 8);
# under the sanitizers below 70 s (CalibrationRun.FindsAHiddenTruthOnThePlant, 47 s; 65 s in
# all), so those get 600 s, this build 300 s: only a hang reaches either.
CTEST_TIMEOUT=${QDD_CTEST_TIMEOUT:-300}
ctest --test-dir build/tests --output-on-failure -j "$JOBS" --timeout "$CTEST_TIMEOUT"

step "C++ tests under AddressSanitizer + UndefinedBehaviorSanitizer"
cmake -S . -B build/asan -DCMAKE_BUILD_TYPE=Debug -DQDD_BUILD_TESTS=ON -DQDD_SANITIZE=ON >/dev/null
cmake --build build/asan -j "$JOBS"
ASAN_OPTIONS=detect_leaks=1 UBSAN_OPTIONS=print_stacktrace=1 \
  ctest --test-dir build/asan --output-on-failure -j "$JOBS" --timeout "$((2 * CTEST_TIMEOUT))"

step "bare-metal cross-compile of the core and firmware app (Cortex-M4F)"
# A compile only, of fewer files than the ESP32 step below: the same bound.
bounded 900 "bare-metal cross-compile" bash firmware/toolchain/check.sh

step "ESP32 layer on the host with SimpleFOC"
# Its build takes about 2 min here (115 s at load average 9); each scenario is bounded in run.sh.
JOBS=$(( JOBS < 2 ? JOBS : 2 )) bounded 900 "ESP32 layer on the host" bash firmware/esp32/host/run.sh
if [ -x "${QDD_ESP32_HOST_OUT:-build/esp32-host}/esp32_host_check" ]; then
  step "HIL suite against two virtual ESP32 fingers (the code a user flashes, behind ptys)"
  # hil.sh bounds its pytest (600 s); this bounds the finger build and start around it too.
  PYTHON="$VENV/bin/python" bounded 900 "HIL suite on the virtual ESP32 fingers" \
    bash firmware/esp32/host/hil.sh tests/hil -q -p no:cacheprovider
fi

if [ -x tests/fuzz/run.sh ]; then
  step "fuzzing (the same inputs every run)"
  # Seed 1 and a fixed number of executions per target (about 90 s in all here, unloaded), so
  # the test command checks the same inputs each time; exploring is `bash tests/fuzz/run.sh`.
  # The bound leaves 18 min for building the three targets with clang and the sanitizers and
  # the executions three times as slow as unloaded.
  bounded 1380 "fuzzing" bash tests/fuzz/run.sh --fixed
fi

step "pytest"
# Each test is bounded by pytest-timeout (pyproject.toml); this bounds the session as a whole
# (collection, fixtures, the interpreter's exit): the suite takes about 9.5 min here (560 s at
# load average 9-10 on the 2 cores).
bounded 1800 "pytest" "$VENV/bin/python" -m pytest -q
