#!/usr/bin/env bash
# Builds the libFuzzer harnesses of fuzz/ (clang 14, ASan + UBSan, in their own build
# folder) and runs each for SECONDS (or N executions), one after another; fails on any
# crash, leak, UB report, timeout, out-of-memory or broken property.
#   scripts/fuzz.sh SECONDS [HARNESS...]     (harnesses: graph set params rig pfm png obj)
#   scripts/fuzz.sh --runs N [HARNESS...]
# MXR_FUZZ_BUILD names another clang tree configured with MXR_FUZZ=ON (run_tests.sh builds
# one: build-asan); MXR_FUZZ_SEED fixes libFuzzer's random seed, so that a run of N
# executions from the same corpus repeats exactly (a find is reproduced by the same command).
# Seeds are read in place: graphs/, schemas/, ../shared/data where present, and small
# files fuzz_inputs writes with mxr's own writers; what a run adds to a corpus stays in
# build-fuzz/corpus/NAME, outside the repo. An input that fails is left in
# build-fuzz/artifacts/NAME/; once the bug is fixed, add it to fuzz/regressions/NAME/, which
# the normal suite replays (ctest -L fuzz).
set -euo pipefail
cd "$(dirname "$0")/.."
usage="usage: scripts/fuzz.sh SECONDS|--runs N [HARNESS...]"
if [ "${1:-}" = --runs ]; then
  budget=(-runs="${2:?$usage}") what="${2} runs"
  shift 2
else
  budget=(-max_total_time="${1:?$usage}") what="$1 s"
  shift
fi
all=(graph set params rig pfm png obj)
harnesses=("${@:-${all[@]}}")
build=${MXR_FUZZ_BUILD:-build-fuzz}

if [ ! -f "$build/CMakeCache.txt" ] || [ ! -f "$build/Makefile" ]; then
  # -O1 and line tables only: enough for libFuzzer's speed and ASan's stack traces, at a
  # fraction of -O2 -g's compile time (CI builds this tree from scratch); asserts stay on.
  cmake -S . -B "$build" -DCMAKE_CXX_COMPILER=clang++-14 -DMXR_FUZZ=ON -DMXR_BUILD_TESTS=OFF \
    -DMXR_BUILD_BENCH=OFF -DMXR_SANITIZE=address,undefined -DCMAKE_BUILD_TYPE=Debug \
    -DCMAKE_CXX_FLAGS_DEBUG="-O1 -gline-tables-only" >/dev/null
fi
cmake --build "$build" -j"$(nproc)" --target fuzzers

inputs=$build/inputs
rm -rf "$inputs"
"$build/bin/fuzz_inputs" "$inputs" graphs/*.json graphs/eval/*.json

# Seeds of one harness: folders and files, linked (not copied) into one folder, because
# libFuzzer reads every file of the folders it is given.
# A fixed-seed run takes its seeds from the repository only, so that it is the same run on
# every machine, with ../shared/data or without.
data=../shared/data
[ -n "${MXR_FUZZ_SEED:-}" ] && data=/nonexistent
seeds() {
  local h=$1 dir=$build/seeds/$1
  rm -rf "$dir" && mkdir -p "$dir"
  local files=()
  case $h in
    graph) files=(graphs/*.json graphs/eval/*.json schemas/*.json) ;;
    set | params) files=("$inputs/$h"/*) ;;
    rig) files=("$inputs"/rig/* "$data"/stereo_calib_chessboard/*.yml "$data"/stereo_calib_chessboard/*.xml) ;;
    pfm) files=("$inputs"/pfm/*) ;;
    png) files=("$inputs"/png/* "$data"/stereo_gt/*/*GT.png "$data"/stereo_gt/*/disp*.pgm) ;;
    obj) files=("$inputs"/obj/*) ;;
  esac
  local n=0
  for f in "${files[@]}"; do
    [ -f "$f" ] && ln -s "$(realpath "$f")" "$dir/$((n++))_$(basename "$f")"
  done
  echo "$dir"
}

status=0
for h in "${harnesses[@]}"; do
  corpus=$build/corpus/$h artifacts=$build/artifacts/$h/ log=$build/logs/$h.log
  mkdir -p "$corpus" "$artifacts" "$build/logs"
  args=("${budget[@]}" -seed="${MXR_FUZZ_SEED:-0}" -timeout=20 -rss_limit_mb=2560 -max_len=65536 -print_final_stats=1
        -artifact_prefix="$artifacts")
  case $h in graph | set | params) args+=(-dict="$inputs/graph.dict") ;; esac
  seed_dir=$(seeds "$h")
  if ASAN_OPTIONS=detect_leaks=1 UBSAN_OPTIONS=print_stacktrace=1 \
    "$build/bin/fuzz_$h" "${args[@]}" "$corpus" fuzz/regressions/"$h" "$seed_dir" >"$log" 2>&1; then
    runs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log")
    echo "fuzz: $h ($what): ${runs:-?} executions, no crash, leak or UB report"
  else
    echo "fuzz: $h FAILED; the input is in $artifacts, the log in $log:" >&2
    grep -E "ERROR|runtime error|property failed|SUMMARY|Test unit written" "$log" | head -20 >&2 || tail -20 "$log" >&2
    status=1
  fi
done
exit $status
