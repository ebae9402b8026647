#!/bin/sh
# with_xvfb.sh COMMAND...: runs COMMAND with DISPLAY set to its own Xvfb. The server picks
# a free display itself (-displayfd), so parallel runs never race for a display number
# as `xvfb-run -a` can.
set -eu
dir=$(mktemp -d)
pid=
cleanup() {
  [ -n "$pid" ] && kill "$pid" 2>/dev/null
  rm -rf "$dir"
}
trap cleanup EXIT
mkfifo "$dir/display"
# -noreset: by default the server resets when its last client leaves, and a test case that
# connects right after the previous one closed its window can hit the reset (seen under
# ASan: "Failed to open display").
Xvfb -displayfd 3 -screen 0 1280x1024x24 -nolisten tcp -noreset 3>"$dir/display" 2>"$dir/log" &
pid=$!
if ! read -r display < "$dir/display"; then
  echo "with_xvfb.sh: Xvfb did not start:" >&2
  cat "$dir/log" >&2
  exit 1
fi
DISPLAY=":$display" "$@"
