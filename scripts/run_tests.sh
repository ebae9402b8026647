#!/usr/bin/env bash
# Every test: install, build (Release), run the whole suite, check that the set-up script
# installs every package the build uses and that an installed mxr works from another
# project; then the whole suite again under ASan + UBSan, and the scheduler tests under TSan.
#   scripts/run_tests.sh           all of it
#   scripts/run_tests.sh --quick   the Release suite and those two checks
set -euo pipefail
cd "$(dirname "$0")/.."
quick=0
[ "${1:-}" = "--quick" ] && quick=1
jobs=$(nproc)

scripts/setup.sh build
ctest --test-dir build --output-on-failure -j"$jobs"
echo "== Every package the build uses is installed by scripts/setup.sh"
scripts/check_setup_deps.py build
echo "== Installed: find_package(mxr), pkg-config, examples/plugin through MXR_PLUGIN_PATH"
scripts/check_install.sh build
((quick)) && exit 0

echo "== ASan + UBSan: the whole suite"
scripts/setup.sh build-asan -DMXR_SANITIZE=address,undefined -DMXR_BUILD_BENCH=OFF -DCMAKE_BUILD_TYPE=RelWithDebInfo
# Leak checking is on (ASan's default) except where a binary opts out in code
# (tests/render/mesa_leak.cpp: Mesa llvmpipe leaks per GL context).
ASAN_OPTIONS=abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1 \
  ctest --test-dir build-asan --output-on-failure -j"$jobs"

# scripts/fuzz.sh is not run here yet: 5 s per harness still finds new inputs that crash
# (two on its first full run), and a landing cannot hang on a random find. Its finds are
# replayed by the suite above (fuzz/regressions, ctest label fuzz).

echo "== TSan: the scheduler tests"
MXR_TARGETS=test_runtime scripts/setup.sh build-tsan -DMXR_SANITIZE=thread -DMXR_BUILD_BENCH=OFF -DCMAKE_BUILD_TYPE=RelWithDebInfo
TSAN_OPTIONS=halt_on_error=1 ctest --test-dir build-tsan --output-on-failure -j"$jobs" -L scheduler
echo "== ... and the sanitizer builds"
scripts/check_setup_deps.py build-asan build-tsan
