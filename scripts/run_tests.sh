#!/usr/bin/env bash
# Every test: install, build (Release), run the whole suite, check that the set-up script
# installs every package the build uses and that an installed mxr works from another
# project; then the whole suite again under ASan + UBSan (clang, whose tree also builds the
# libFuzzer harnesses, each then run for a fixed budget), and the scheduler tests under TSan.
#   scripts/run_tests.sh           all of it
#   scripts/run_tests.sh --quick   the Release suite and those two checks
set -euo pipefail
cd "$(dirname "$0")/.."
quick=0
[ "${1:-}" = "--quick" ] && quick=1
jobs=$(nproc)
# Each stage's wall time, so a slow CI run says where its time went.
t0=$SECONDS t=$SECONDS
stage() { echo "== $* (the stage before took $((SECONDS - t)) s, $((SECONDS - t0)) s so far)"; t=$SECONDS; }
# The sanitizer trees build at -O1 with line tables only (-g1): ASan and TSan reports keep
# file:line, and a file compiles in about half the CPU time of RelWithDebInfo's -O2 -g.
sanitizer_flags=(-DMXR_BUILD_BENCH=OFF -DCMAKE_BUILD_TYPE=RelWithDebInfo "-DCMAKE_CXX_FLAGS_RELWITHDEBINFO=-O1 -g1 -DNDEBUG")

stage "Release: set-up and build"
scripts/setup.sh build
stage "Release: the whole suite"
ctest --test-dir build --output-on-failure -j"$jobs"
stage "Every package the build uses is installed by scripts/setup.sh"
scripts/check_setup_deps.py build
stage "Installed: find_package(mxr), pkg-config, examples/plugin through MXR_PLUGIN_PATH"
scripts/check_install.sh build
((quick)) && { stage "done"; exit 0; }

stage "ASan + UBSan: build (clang 14, with the libFuzzer harnesses)"
scripts/setup.sh build-asan -DCMAKE_CXX_COMPILER=clang++-14 -DMXR_FUZZ=ON -DMXR_SANITIZE=address,undefined \
  "${sanitizer_flags[@]}"
stage "ASan + UBSan: the whole suite"
# Leak checking is on (ASan's default) except where a binary opts out in code
# (tests/render/mesa_leak.cpp: Mesa llvmpipe leaks per GL context).
ASAN_OPTIONS=abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1 \
  ctest --test-dir build-asan --output-on-failure -j"$jobs"

stage "Fuzz: every harness, a fixed number of executions from a fixed seed"
# A fixed seed (and seeds from the repository only) makes the budget the same run on every
# machine, so a find fails every run alike and the same command reproduces it. Long random
# runs: scripts/fuzz.sh SECONDS (or --runs N).
MXR_FUZZ_BUILD=build-asan MXR_FUZZ_SEED=1 scripts/fuzz.sh --runs 10000

stage "TSan: build the scheduler tests"
MXR_TARGETS=test_runtime scripts/setup.sh build-tsan -DMXR_SANITIZE=thread "${sanitizer_flags[@]}"
stage "TSan: the scheduler tests"
TSAN_OPTIONS=halt_on_error=1 ctest --test-dir build-tsan --output-on-failure -j"$jobs" -L scheduler
stage "... and the sanitizer builds use only packages setup.sh installs"
scripts/check_setup_deps.py build-asan build-tsan
stage "done"
