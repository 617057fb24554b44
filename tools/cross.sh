#!/usr/bin/env bash
# Cross targets (issue 7): build the library, the C test and the unit tests for aarch64 and
# 32-bit ARM hard-float Linux and run them under qemu-user; compare a pipeline's results
# bit for bit between x86-64 and aarch64; build nuc_c.cpp for a bare-metal Cortex-M7
# (arm-none-eabi, newlib) as an object, with and without exceptions, and report its size.
# Usage: tools/cross.sh [work-dir] [host-build-dir]   (defaults: build-cross, build)
#   The x86-64 reference links the host build's libnuc.a when there is one (tools/test.sh
#   made it; -O3 there against -O1 here: without FMA contraction or fast-math the
#   optimisation level does not change a result), else compiles nuc_c.cpp itself.
#   NUC_CROSS_TESTS="doctest filter"   run only matching unit tests under qemu (-tc=...)
#   NUC_CROSS_EXCLUDE="filters"         unit tests not run under qemu (-tce=...); the default
#                                       leaves out the few brute-force-heavy cases (they run
#                                       natively in tools/test.sh); "" runs them all
#   NUC_CROSS_UNIT=0                    skip the unit tests (C tests and comparison only)
# Cross builds are -O1 (qemu runs the code, speed does not matter). Debian 12 packages are
# installed with apt-get if missing. Prints one line per step with its time.
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT=$PWD
tools/deps.sh g++-aarch64-linux-gnu g++-arm-linux-gnueabihf qemu-user gcc-arm-none-eabi \
  libstdc++-arm-none-eabi-newlib
W=${1:-build-cross}
case "$W" in /*) ;; *) W="$ROOT/$W" ;; esac
mkdir -p "$W/inc"
SADDLE="$ROOT/../shared/data/remeshed_saddle.stl"
T0=$SECONDS
step_start=$SECONDS
step() { echo "== cross: $1"; step_start=$SECONDS; }
done_step() { echo "   ($(( SECONDS - step_start )) s)"; }

# Header-only dependencies for the cross compilers: only the headers themselves, never the
# host's /usr/include (its glibc headers are x86-64's).
ln -sf /usr/include/nanoflann.hpp "$W/inc/nanoflann.hpp"
ln -sfn /usr/include/doctest "$W/inc/doctest"

# x86-64 reference for the bit-for-bit comparison (plain host build of the same program)
step "x86-64 reference run of tests/c_determinism.c"
mkdir -p "$W/x86_64"
HOST=${2:-build}
case "$HOST" in /*) ;; *) HOST="$ROOT/$HOST" ;; esac
if [ -f "$HOST/libnuc.a" ] && [ "$HOST/libnuc.a" -nt nuc.hpp ] && [ "$HOST/libnuc.a" -nt nuc_c.cpp ] &&
   ! grep -q '^NUC_SANITIZE:BOOL=ON' "$HOST/CMakeCache.txt"; then
  REF_LIB="$HOST/libnuc.a"
else
  g++ -std=c++17 -O1 -ffp-contract=off -I. -I/usr/include/eigen3 -isystem "$W/inc" -c nuc_c.cpp -o "$W/x86_64/nuc_c.o"
  REF_LIB="$W/x86_64/nuc_c.o"
fi
echo "   reference library: $REF_LIB"
gcc -std=c99 -O1 -Wall -Wextra -pedantic -I. tests/c_determinism.c "$REF_LIB" -lstdc++ -lm \
    -o "$W/x86_64/c_determinism"
"$W/x86_64/c_determinism" "$SADDLE" >"$W/x86_64/determinism.txt"
done_step

# -fno-rtti needs the core free of dynamic_cast/typeid; until it is, the firmware builds
# drop -fno-rtti (and say where) but keep -fno-exceptions, which is the hard requirement.
NOEXC=(-fno-exceptions -fno-rtti)
rtti_uses=$(grep -n 'dynamic_cast\|typeid' src/*.hpp || true)
if [ -n "$rtti_uses" ]; then
  echo "   note: RTTI still used, so -fno-rtti is left out: $rtti_uses"
  NOEXC=(-fno-exceptions)
fi

step "x86-64 firmware configuration: ${NOEXC[*]} (NUC_NO_NANOFLANN), the C tests"
mkdir -p "$W/noexc"
g++ -std=c++17 -O1 "${NOEXC[@]}" -ffp-contract=off -I. -I/usr/include/eigen3 -c nuc_c.cpp -o "$W/noexc/nuc_c.o"
if nm -C "$W/noexc/nuc_c.o" | grep -q nanoflann; then echo "nanoflann is still compiled in"; exit 1; fi
for t in c_api c_stages c_determinism; do
  gcc -std=c99 -O1 -DNUC_SOURCE_DIR="\"$ROOT\"" -I. "tests/$t.c" "$W/noexc/nuc_c.o" -lstdc++ -lm -o "$W/noexc/$t"
done
(cd "$W/noexc" && ./c_api && ./c_stages)
"$W/noexc/c_determinism" "$SADDLE" >"$W/noexc/determinism.txt"
if cmp -s "$W/x86_64/determinism.txt" "$W/noexc/determinism.txt"; then
  echo "   same results as the default build, bit for bit (nuc's kd-tree in place of nanoflann)"
else
  echo "   results differ from the default build:"; diff "$W/x86_64/determinism.txt" "$W/noexc/determinism.txt" || true
fi
done_step

# brute-force checks that take minutes under qemu at -O1 (measured: 190 s, 120 s, 60 s, 27 s),
# and the optimiser's and plan's own suites (minutes each under qemu; the plan's result is
# compared bit for bit by tests/c_determinism.c instead)
CROSS_EXCLUDE_DEFAULT="bspline: point inversion*,bspline: sampling is area-uniform*,bspline: the frontal bunny patch*"
CROSS_EXCLUDE_DEFAULT+=",optimise_path:*,plan_path:*,IncrementalCoverage:*,coverage state:*"

build_linux() {  # build_linux TRIPLE QEMU_CPU_NAME
  local triple=$1 qemu=$2 dir="$W/$1"
  step "$triple: configure and build (-O1): library, C tests, unit tests"
  cmake -S . -B "$dir" -DCMAKE_SYSTEM_NAME=Linux -DCMAKE_SYSTEM_PROCESSOR="${triple%%-*}" \
        -DCMAKE_C_COMPILER="$triple-gcc" -DCMAKE_CXX_COMPILER="$triple-g++" \
        -DCMAKE_BUILD_TYPE=Release -DCMAKE_CXX_FLAGS_RELEASE=-O1 -DCMAKE_C_FLAGS_RELEASE=-O1 -DCMAKE_CXX_FLAGS=-Wno-psabi \
        -DNANOFLANN_INCLUDE_DIR="$W/inc" -DDOCTEST_INCLUDE_DIR="$W/inc" -DNUC_BUILD_CLI=OFF \
        -DCMAKE_CROSSCOMPILING_EMULATOR="qemu-$qemu;-L;/usr/$triple" >/dev/null
  local targets="nuc_c_api_test nuc_c_stages_test nuc_c_memory_test nuc_shared"
  [ "${NUC_CROSS_UNIT:-1}" = 1 ] && targets="$targets nuc_tests"
  cmake --build "$dir" -j2 --target $targets
  "$triple-gcc" -std=c99 -O1 -Wall -Wextra -pedantic -I. tests/c_determinism.c "$dir/libnuc.a" -lstdc++ -lm \
      -o "$dir/c_determinism"
  file -b "$dir/nuc_tests" | cut -d, -f1-2
  done_step

  step "$triple: tests under qemu-$qemu"
  for t in nuc_c_api_test nuc_c_stages_test nuc_c_memory_test; do
    (cd "$dir" && "qemu-$qemu" -L "/usr/$triple" "./$t" | tail -1)
  done
  local filter=()
  [ -n "${NUC_CROSS_TESTS:-}" ] && filter=("-tc=$NUC_CROSS_TESTS")
  local exclude=${NUC_CROSS_EXCLUDE-$CROSS_EXCLUDE_DEFAULT}
  [ -n "$exclude" ] && filter+=("-tce=$exclude")
  if [ "${NUC_CROSS_UNIT:-1}" = 1 ]; then
    local t=$SECONDS
    (cd "$dir" && "qemu-$qemu" -L "/usr/$triple" ./nuc_tests "${filter[@]}" | tail -4)
    echo "   unit tests under qemu: $(( SECONDS - t )) s"
  fi
  "qemu-$qemu" -L "/usr/$triple" "$dir/c_determinism" "$SADDLE" >"$dir/determinism.txt"
  done_step
}

build_linux aarch64-linux-gnu aarch64
build_linux arm-linux-gnueabihf arm

step "bit-for-bit: x86-64 vs aarch64 vs armhf (tests/c_determinism.c)"
cat "$W/x86_64/determinism.txt"
cmp "$W/x86_64/determinism.txt" "$W/aarch64-linux-gnu/determinism.txt"
echo "   aarch64: identical"
if cmp -s "$W/x86_64/determinism.txt" "$W/arm-linux-gnueabihf/determinism.txt"; then
  echo "   armhf: identical"
else
  echo "   armhf: differs (reported, not required):"; diff "$W/x86_64/determinism.txt" "$W/arm-linux-gnueabihf/determinism.txt" || true
fi
done_step

step "bare metal: arm-none-eabi-g++ nuc_c.cpp for Cortex-M7 (newlib): object and linked image sizes"
CPU=(-mcpu=cortex-m7 -mthumb -mfpu=fpv5-d16 -mfloat-abi=hard)
M7=(-std=c++17 "${CPU[@]}" -Os -ffunction-sections -fdata-sections -ffp-contract=off -Wno-psabi -DNUC_NO_THREADS
    -DNDEBUG -I. -isystem /usr/include/eigen3 -isystem "$W/inc")
arm-none-eabi-gcc -std=c99 "${CPU[@]}" -Os -Wall -Wextra -pedantic -I. -c examples/c/firmware.c -o "$W/firmware.o"
for mode in exceptions no-exceptions; do
  if [ $mode = exceptions ]; then flags=(-fexceptions); else flags=("${NOEXC[@]}"); fi
  # without exceptions nuc.hpp defines NUC_NO_NANOFLANN itself (nanoflann throws)
  if ! arm-none-eabi-g++ "${M7[@]}" "${flags[@]}" -c nuc_c.cpp -o "$W/nuc_c_m7_$mode.o" 2>"$W/$mode.log"; then
    echo "   ${flags[*]}: nuc_c.cpp does not compile:"; grep -m5 error "$W/$mode.log"; exit 1
  fi
  arm-none-eabi-g++ "${CPU[@]}" "${flags[@]}" --specs=nano.specs --specs=nosys.specs -Wl,--gc-sections \
      "$W/firmware.o" "$W/nuc_c_m7_$mode.o" -o "$W/firmware_$mode.elf" 2>"$W/link_$mode.log" || {
    cat "$W/link_$mode.log"; exit 1; }
  echo "   ${flags[*]}: the whole C ABI as an object, and examples/c/firmware.c linked (mesh + skeleton only):"
  arm-none-eabi-size "$W/nuc_c_m7_$mode.o" "$W/firmware_$mode.elf" | sed 's|'"$W"'/||'
done
done_step

echo "== cross: all checks passed in $(( SECONDS - T0 )) s"
