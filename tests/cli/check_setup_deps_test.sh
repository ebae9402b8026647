#!/usr/bin/env bash
# scripts/check_setup_deps.py on small fake build trees and set-up scripts: it fails, naming
# the package, when a used package is not installed; it counts packages apt pulls in for
# the listed ones, never words in comments, and files no package owns.
#   tests/cli/check_setup_deps_test.sh     (from the repository root; exit 77 = skipped)
set -uo pipefail
check=scripts/check_setup_deps.py
if ! command -v dpkg-query >/dev/null || ! command -v apt-cache >/dev/null; then
  echo "SKIP: no dpkg / apt-cache (not a Debian system)"
  exit 77
fi
for pkg in nlohmann-json3-dev libspdlog-dev libfmt-dev; do
  if ! dpkg-query -W -f='${Status}' "$pkg" 2>/dev/null | grep -q "install ok installed"; then
    echo "SKIP: $pkg is not installed (scripts/setup.sh installs it)"
    exit 77
  fi
done

dir=$(mktemp -d)
trap 'rm -rf "$dir"' EXIT
failures=0

# A build tree that found nlohmann_json at configure and read a fmt header (libfmt-dev,
# which libspdlog-dev depends on) and, optionally, a header that is in no package.
fake_build() {
  local b=$dir/$1
  mkdir -p "$b/CMakeFiles/x.dir"
  echo "nlohmann_json_DIR:PATH=/usr/share/cmake/nlohmann_json" >"$b/CMakeCache.txt"
  printf 'x.o: /usr/include/nlohmann/json.hpp \\\n /usr/include/fmt/core.h %s\n' "${2:-}" \
    >"$b/CMakeFiles/x.dir/x.cpp.o.d"
  echo "$b"
}
script() {
  printf '#!/bin/sh\n%s\n' "$2" >"$dir/$1"
  echo "$dir/$1"
}
# expect NAME EXIT_CODE PATTERN ARGS...: the checker exits EXIT_CODE and prints PATTERN
expect() {
  local name=$1 want=$2 pattern=$3
  shift 3
  local out code
  out=$("$check" "$@" 2>&1)
  code=$?
  if [ "$code" -ne "$want" ] || ! grep -qE -- "$pattern" <<<"$out"; then
    echo "FAIL: $name: exit $code (want $want), output should match /$pattern/:"
    sed 's/^/    /' <<<"$out"
    failures=$((failures + 1))
  else
    echo "ok: $name"
  fi
}

build=$(fake_build ok)
expect "both packages listed" 0 "every package .* is installed" \
  "$build" --script "$(script full.sh 'apt-get install nlohmann-json3-dev libspdlog-dev')"
expect "a hard dependency of a listed package counts" 0 "is installed" \
  "$build" --script "$(script dep.sh 'packages=(nlohmann-json3-dev libspdlog-dev)')"
expect "a used package not listed" 1 "nlohmann-json3-dev +find_package\(nlohmann_json\)" \
  "$build" --script "$(script no_json.sh 'apt-get install libspdlog-dev')"
expect "a package named in a comment only" 1 "nlohmann-json3-dev" \
  "$build" --script "$(script comment.sh "$(printf 'apt-get install libspdlog-dev  # not nlohmann-json3-dev\n# nlohmann-json3-dev')")"
expect "a header of no package" 1 "no Debian package.*/usr/local/include/mxr_not_packaged.h" \
  "$(fake_build unowned /usr/local/include/mxr_not_packaged.h)" --script "$dir/full.sh"
expect "no build tree" 2 "no $dir/none/CMakeCache.txt" "$dir/none" --script "$dir/full.sh"
expect "no set-up script" 2 "no set-up script" "$build" --script "$dir/none.sh"

exit $((failures > 0))
