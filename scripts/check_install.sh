#!/usr/bin/env bash
# mxr as another project meets it: installs a build into a temporary prefix, builds and tests
# examples/plugin against the installed package (find_package), runs a graph with the
# plugin's node through MXR_PLUGIN_PATH with the installed graphrun, builds and runs
# examples/embed (the README's embedding example: Pipeline and a tap), and compiles and runs
# a program that includes every installed header, built with pkg-config's flags.
#   scripts/check_install.sh [BUILD_DIR]      (default build; run from anywhere)
set -euo pipefail
repo=$(cd "$(dirname "$0")/.." && pwd)
build=$(cd "${1:-$repo/build}" && pwd)
work=$(mktemp -d "${TMPDIR:-/tmp}/mxr_check_install.XXXXXX")
trap 'rm -rf "$work"' EXIT
prefix=$work/prefix
libdir=$prefix/$(sed -n 's/^CMAKE_INSTALL_LIBDIR:PATH=//p' "$build/CMakeCache.txt")
jobs=$(nproc)
fail() {
  echo "check_install: $*" >&2
  exit 1
}

cmake --install "$build" --prefix "$prefix" >/dev/null

# The example plugin, configured against the prefix alone.
cmake -S "$repo/examples/plugin" -B "$work/plugin" -DCMAKE_BUILD_TYPE=Release -DCMAKE_PREFIX_PATH="$prefix" >/dev/null
cmake --build "$work/plugin" -j"$jobs" >/dev/null
ctest --test-dir "$work/plugin" --output-on-failure >/dev/null || {
  ctest --test-dir "$work/plugin" --output-on-failure
  fail "examples/plugin's test failed"
}

# Its node in a graph, found through MXR_PLUGIN_PATH (the build folder) by the installed
# graphrun, run from elsewhere.
(cd "$work" && MXR_PLUGIN_PATH="$work/plugin" "$prefix/bin/graphrun" run "$repo/examples/plugin/skin.json" \
  --set out.path="$work/skin.jsonl" --frames 10 --quiet) || fail "the plugin graph failed"
masks=$(grep -c '"type":"mask","value":{"rows":240,"cols":320,"type":"8UC1"' "$work/skin.jsonl" || true)
[ "$masks" -eq 10 ] || fail "the plugin graph wrote $masks masks of 320x240, not 10: $(head -c 300 "$work/skin.jsonl")"
MXR_PLUGIN_PATH="$work/plugin" "$prefix/bin/graphrun" nodes | grep -q "^plugin $work/plugin/libmxr_skin.so:" ||
  fail "graphrun nodes does not name the plugin"

# The README's embedding example, against the prefix, on an installed graph. The README
# quotes it from its first #include on.
sed -n '/^## Install and use from another project/,/^## /p' "$repo/README.md" | sed -n '/^```cpp$/,/^```$/p' | sed '1d;$d' >"$work/readme_embed.cpp"
sed -n '/^#include/,$p' "$repo/examples/embed/embed.cpp" | cmp -s - "$work/readme_embed.cpp" ||
  fail "the README's embedding example is not examples/embed/embed.cpp: $(sed -n '/^#include/,$p' "$repo/examples/embed/embed.cpp" | diff - "$work/readme_embed.cpp" | head -5)"
cmake -S "$repo/examples/embed" -B "$work/embed" -DCMAKE_BUILD_TYPE=Release -DCMAKE_PREFIX_PATH="$prefix" >/dev/null
cmake --build "$work/embed" -j"$jobs" >/dev/null
(cd "$work" && "$work/embed/embed" "$prefix/share/mxr/graphs/test_pattern.json" >"$work/embed.txt") ||
  fail "examples/embed failed: $(cat "$work/embed.txt")"
grep -q "^30 frames read from src.image, " "$work/embed.txt" && [ -s "$work/embed.avi" ] ||
  fail "examples/embed did not write its video and read 30 frames: $(cat "$work/embed.txt")"

# The Python module (where the build has it), from the prefix alone: it finds the installed
# libraries through its rpath, and reads a tap as numpy.
python_dir=$prefix/$(sed -n 's/^MXR_PYTHON_INSTALL_DIR:STRING=//p' "$build/CMakeCache.txt")
if [ -d "$python_dir/mxr" ]; then
  (cd "$work" && PYTHONPATH="$python_dir" /usr/bin/python3 - "$python_dir" >"$work/python.txt" 2>&1 <<'EOF'
import sys
import mxr
assert mxr.__file__.startswith(sys.argv[1]), mxr.__file__
g = mxr.Graph.from_json({"format": "mxr.graph", "version": 1, "partitions": {"pool": {"threads": 2}},
                         "nodes": [{"id": "src", "type": "source.test_pattern", "partition": "pool",
                                    "params": {"count": 5, "width": 32, "height": 24}},
                                   {"id": "out", "type": "sink.null", "partition": "pool"}],
                         "edges": [{"from": "src.image", "to": "out.in"}]})
t = g.tap("src.image", capacity=8, policy="block")
g.start()
shapes = [p.value.shape for p in t]
g.wait()
print(len(shapes), "frames of", shapes[0])
EOF
  ) || fail "the installed Python module failed: $(cat "$work/python.txt")"
  grep -q "^5 frames of (24, 32, 3)$" "$work/python.txt" || fail "the installed Python module read: $(cat "$work/python.txt")"
fi

# Every installed header, through pkg-config: they need only the package's dependencies.
export PKG_CONFIG_PATH="$libdir/pkgconfig${PKG_CONFIG_PATH:+:$PKG_CONFIG_PATH}"
{
  (cd "$prefix/include" && find mxr -name '*.hpp' | sort | sed 's|.*|#include <&>|')
  cat <<'EOF'
#include <iostream>
int main() { std::cout << mxr::builtin_registry().all().size() << " node types\n"; }
EOF
} >"$work/headers.cpp"
# OpenCV 4.6's headers warn under C++20 (-Wdeprecated-enum-enum-conversion) where CMake would
# include them as system headers.
# shellcheck disable=SC2046  # pkg-config's flags are words
c++ -std=c++20 -Wno-deprecated-enum-enum-conversion "$work/headers.cpp" -o "$work/headers" $(pkg-config --cflags --libs mxr) || fail "the installed headers do not compile with pkg-config's flags"
LD_LIBRARY_PATH="$libdir" "$work/headers" | grep -q " node types" || fail "a program built with pkg-config's flags does not run"

echo "check_install: installed into a prefix; examples/plugin built and tested against it, its graph run; examples/embed built and run; the Python module (if built) imported and run; every header compiles with pkg-config's flags"
