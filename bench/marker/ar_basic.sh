#!/usr/bin/env bash
# The thesis's basic AR application (5.3.2: a cube on a marker over VGA video at 30 Hz),
# measured as the thesis measured ARToolKit, GoblinXNA and its framework: the process's CPU
# (of one core), its peak RSS, and capture-to-render latency, for the ArUco variant (OpenCV's
# tutorial photo looped, needs ../shared/data) and the AprilTag one (mxr's synthetic scene),
# each through graphrun as a user runs it, REPEAT times (default 3; the table gives medians).
#   bench/marker/ar_basic.sh [REPEAT] [--set ID.PARAM=VALUE]...
set -euo pipefail
cd "$(dirname "$0")/../.."
repeat=3
if [[ ${1:-} =~ ^[0-9]+$ ]]; then repeat=$1 && shift; fi
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
graphs=(graphs/eval/ar_basic_apriltag.json)
if [ -d ../shared/data/markers ]; then
  graphs+=(graphs/eval/ar_basic_aruco.json)
else
  echo "ar_basic: ../shared/data/markers is absent: the ArUco variant is skipped" >&2
fi
for g in "${graphs[@]}"; do
  for ((i = 0; i < repeat; ++i)); do
    build/bin/graphrun run "$g" --quiet --stats-json "$out/$(basename "$g" .json).$i.json" "$@"
  done
done
python3 - "$out" <<'PY'
import glob, json, os, statistics, sys
runs = {}
for f in sorted(glob.glob(os.path.join(sys.argv[1], "*.json"))):
    runs.setdefault(os.path.basename(f).split(".")[0], []).append(json.load(open(f)))
med = lambda rs, f: statistics.median(f(r) for r in rs)
print("| graph | frames | fps | CPU, % of one core | peak RSS | latency p50 | p99 | node p50s |")
print("|---|---|---|---|---|---|---|---|")
for name, rs in runs.items():
    nodes = ", ".join(f"{n} {med(rs, lambda r: r['nodes'][n]['p50_ms']):.2f} ms" for n in rs[0]["nodes"])
    print(f"| {name} | {rs[0]['frames']} | {med(rs, lambda r: r['frames'] / r['wall_s']):.1f} "
          f"| {med(rs, lambda r: 100 * r['cpu_s'] / r['wall_s']):.0f} % "
          f"| {med(rs, lambda r: r['peak_rss_kb'] / 1024):.0f} MB "
          f"| {med(rs, lambda r: r['latency_ms']['p50']):.1f} ms | {med(rs, lambda r: r['latency_ms']['p99']):.1f} ms | {nodes} |")
PY
