#!/usr/bin/env bash
# Cross-compiles the portable core (cpp/lib/*.cpp, which instantiate every core header for float)
# and the firmware app (firmware/app/*.cpp, globbed) for a bare-metal Cortex-M4F with the
# firmware's flags, links them with newlib around mcu_main.cpp (a FingerController<float> tick
# loop), and prints the code size. Exits non-zero on any warning, error or link failure.
# Usage: bash firmware/toolchain/check.sh      (from anywhere; output in build/cortex-m4/)
set -euo pipefail
cd "$(dirname "$0")/../.."
ROOT=$PWD
OUT=${QDD_CROSS_OUT:-$ROOT/build/cortex-m4}
CXX=${ARM_CXX:-arm-none-eabi-g++}
SIZE=${ARM_SIZE:-arm-none-eabi-size}
EIGEN_INCLUDE=${EIGEN_INCLUDE:-/usr/include/eigen3}

for tool in "$CXX" "$SIZE"; do
  command -v "$tool" >/dev/null || { echo "check.sh: $tool not found (apt install gcc-arm-none-eabi libnewlib-arm-none-eabi)" >&2; exit 1; }
done
[ -f "$EIGEN_INCLUDE/Eigen/Core" ] || { echo "check.sh: Eigen not found in $EIGEN_INCLUDE (apt install libeigen3-dev)" >&2; exit 1; }

# -Wdouble-promotion: the ESP32/M4 FPU is single precision, so a stray double literal in the core
# would fall back to software double maths; it is an error here.
FLAGS=(-mcpu=cortex-m4 -mthumb -mfloat-abi=hard -mfpu=fpv4-sp-d16 -O2 -std=c++17
       -fno-exceptions -fno-rtti -Werror -Wall -Wextra -Wdouble-promotion
       -ffunction-sections -fdata-sections)
# Eigen must not allocate or print on the MCU (as in the host's qdd::core target); its own
# headers are system headers, so only the project's code is held to the warnings above.
DEFS=(-DEIGEN_NO_MALLOC -DEIGEN_NO_IO -DNDEBUG)
INCS=(-I "$ROOT/cpp/include" -I "$ROOT/firmware/app" -isystem "$EIGEN_INCLUDE")

shopt -s nullglob
CORE_SOURCES=("$ROOT"/cpp/lib/*.cpp)
APP_SOURCES=("$ROOT"/firmware/app/*.cpp)
MAIN_SOURCE="$ROOT/firmware/toolchain/mcu_main.cpp"
[ ${#CORE_SOURCES[@]} -gt 0 ] || { echo "check.sh: no cpp/lib/*.cpp to compile" >&2; exit 1; }

rm -rf "$OUT"
mkdir -p "$OUT/obj"
echo "compiler: $("$CXX" --version | head -n1)"
echo "flags:    ${FLAGS[*]}"
OBJECTS=()
for src in "${CORE_SOURCES[@]}" "${APP_SOURCES[@]}" "$MAIN_SOURCE"; do
  rel=${src#"$ROOT"/}
  obj="$OUT/obj/${rel//\//_}"  # named after its folder: equal basenames do not collide
  obj="${obj%.cpp}.o"
  echo "  CXX $rel"
  if ! "$CXX" "${FLAGS[@]}" "${DEFS[@]}" "${INCS[@]}" -c "$src" -o "$obj"; then
    echo "check.sh: $rel does not compile for the Cortex-M4F (flags above)" >&2
    exit 1
  fi
  OBJECTS+=("$obj")
done

LINK=(-mcpu=cortex-m4 -mthumb -mfloat-abi=hard -mfpu=fpv4-sp-d16 --specs=nosys.specs
      -Wl,--gc-sections -Wl,-Map="$OUT/mcu_main.map")
"$CXX" "${LINK[@]}" "${OBJECTS[@]}" -o "$OUT/mcu_main.elf"

# The same link around an empty main measures what newlib's start-up code alone costs, so the
# difference is the code the core (and the libm functions it calls) adds.
printf 'int main() { return 0; }\n' > "$OUT/empty_main.cpp"
"$CXX" "${FLAGS[@]}" -c "$OUT/empty_main.cpp" -o "$OUT/empty_main.o"
"$CXX" "${LINK[@]/mcu_main.map/empty_main.map}" "$OUT/empty_main.o" -o "$OUT/empty_main.elf"

echo
echo "object sizes (before --gc-sections):"
"$SIZE" "${OBJECTS[@]}" | sed "s|$OUT/obj/||"
echo
"$SIZE" "$OUT/mcu_main.elf" "$OUT/empty_main.elf" | sed "s|$OUT/||"
text_of() { "$SIZE" "$1" | awk 'NR == 2 { print $1 }'; }
total=$(text_of "$OUT/mcu_main.elf")
base=$(text_of "$OUT/empty_main.elf")
echo
echo "core code size: $((total - base)) bytes text (FingerController<float> loop $total - newlib baseline $base)"

# Float only: a double-precision soft-float helper or libm double function in the linked loop
# means some core code computes in double (slow on the MCU's single-precision FPU).
NM=${ARM_NM:-arm-none-eabi-nm}
doubles=$("$NM" "$OUT/mcu_main.elf" | awk '{ print $NF }' |
          grep -E '^(__aeabi_(d[a-z0-9]+|f2d|[iul]2d|ui2d)|__(add|sub|mul|div)df3|__extendsfdf2|(sin|cos|tan|atan2|acos|asin|sqrt|fmod|floor|exp|log|pow|lround)|__ieee754_(sqrt|fmod|acos|atan2|rem_pio2|exp|log|pow))$' || true)
if [ -n "$doubles" ]; then
  echo "check.sh: double-precision code linked into the float control loop:" >&2
  echo "$doubles" | sed 's/^/  /' >&2
  exit 1
fi
echo "float only: no double-precision helpers linked"
ram=$("$NM" -S --radix=d "$OUT/mcu_main.elf" | awk '$4 == "g_finger_controller" { print $2 + 0 }')
echo "FingerController<float> state: ${ram:-?} bytes RAM per finger"
