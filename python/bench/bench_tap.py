#!/usr/bin/python3
"""The cost per packet of a tap read from Python and of a Python node, beside the C++
passthrough they are compared with, on the same stream: a still 64x48 test pattern (drawn
once, so the source costs ~nothing) into sink.null, 20000 packets a run.

  base:         source -> sink.null
  passthrough:  source -> util.passthrough -> sink.null      (one more C++ node)
  passthrough1: the same, util.passthrough in a 1-thread partition of its own, as a Python
                node runs: what crossing partitions costs by itself
  tap:          base + a `block` tap on source.image, every packet read in Python as numpy
  pynode:       source -> py.passthrough -> sink.null        (a Python node emitting its input
                                                             array: the same packet, no copy)

Each run is timed from start() to the end of wait(); the script prints the median of
`--repeat` runs of each and the per-packet difference to base.

  PYTHONPATH=build/python /usr/bin/python3 python/bench/bench_tap.py [--packets N] [--repeat R]
"""
import argparse
import statistics
import sys
import threading
import time

import mxr


@mxr.register
class Passthrough:
    type = "py.passthrough"
    inputs = {"in": "image.bgr8"}
    outputs = {"out": "image.bgr8"}

    def process(self, ctx):
        ctx.emit("out", ctx.inputs["in"])


def doc(middle, packets, own_partition=False):
    nodes = [{"id": "src", "type": "source.test_pattern", "partition": "vision",
              "params": {"pattern": "bars", "width": 64, "height": 48, "count": packets}},
             {"id": "out", "type": "sink.null", "partition": "vision"}]
    edges = [{"from": "src.image", "to": "out.in"}]
    if middle:
        nodes.append({"id": "pass", "type": middle, "partition": "own" if own_partition else "vision"})
        edges = [{"from": "src.image", "to": "pass.in"}, {"from": "pass.out", "to": "out.in"}]
    return {"format": "mxr.graph", "version": 1, "partitions": {"vision": {"threads": 2}, "own": {"threads": 1}},
            "nodes": nodes, "edges": edges}


def timed(kind, packets):
    middle = {"passthrough": "util.passthrough", "passthrough1": "util.passthrough", "pynode": "py.passthrough"}.get(kind)
    g = mxr.Graph.from_json(doc(middle, packets, own_partition=kind == "passthrough1"))
    tap = g.tap("src.image", capacity=64, policy="block") if kind == "tap" else None
    read = [0]

    def drain():
        for p in tap:
            read[0] += p.value.shape[0] > 0
    reader = threading.Thread(target=drain) if tap else None
    t0 = time.perf_counter()
    g.start()
    if reader:
        reader.start()
    g.wait()
    if reader:
        reader.join()
    elapsed = time.perf_counter() - t0
    if tap and read[0] != packets:
        sys.exit("tap read %d of %d packets" % (read[0], packets))
    return elapsed


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--packets", type=int, default=20000)
    ap.add_argument("--repeat", type=int, default=5)
    a = ap.parse_args()
    kinds = ["base", "passthrough", "passthrough1", "tap", "pynode"]
    runs = {k: [] for k in kinds}
    for _ in range(a.repeat):  # interleaved, so load on the machine hits every kind alike
        for k in kinds:
            runs[k].append(timed(k, a.packets))
    base = statistics.median(runs["base"])
    for k in kinds:
        m = statistics.median(runs[k])
        print("%-12s median %.3f s for %d packets = %.2f us/packet; %+.2f us/packet vs base  (runs: %s)" % (
            k, m, a.packets, m / a.packets * 1e6, (m - base) / a.packets * 1e6,
            " ".join("%.3f" % r for r in runs[k])))


if __name__ == "__main__":
    main()
