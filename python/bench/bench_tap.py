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
  tapread:      the reader's own cost: base run to its end with a `block` tap big enough for
                the whole stream, then only the reading of the full tap is timed (its
                us/packet is the figure; "vs base" does not apply)

Each run is timed from start() to the end of wait(); the script prints the median of
`--repeat` runs of each and the per-packet difference to base. One untimed tap run comes
first, so that numpy's import (on the first array made) is in no timed run.

  PYTHONPATH=build/python /usr/bin/python3 python/bench/bench_tap.py [--packets N] [--repeat R]
                                                                     [--kinds base,tap,...]
"""
import argparse
import statistics
import sys
import threading
import time

import mxr
import numpy  # noqa: F401  imported here, not inside the first timed run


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


def read_all(tap):
    n = 0
    for p in tap:
        n += p.value.shape[0] > 0
    return n


def timed(kind, packets):
    if kind == "tapread":
        g = mxr.Graph.from_json(doc(None, packets))
        # One more than the stream: a full block tap would hold back the source's last
        # firing, the one that finds its stream over, and run() would never end.
        tap = g.tap("src.image", capacity=packets + 1, policy="block")
        g.run()
        t0 = time.perf_counter()
        if read_all(tap) != packets:
            sys.exit("tapread: the tap did not hold all %d packets" % packets)
        return time.perf_counter() - t0
    middle = {"passthrough": "util.passthrough", "passthrough1": "util.passthrough", "pynode": "py.passthrough"}.get(kind)
    g = mxr.Graph.from_json(doc(middle, packets, own_partition=kind == "passthrough1"))
    tap = g.tap("src.image", capacity=64, policy="block") if kind == "tap" else None
    read = [0]

    def drain():
        read[0] = read_all(tap)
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
    ap.add_argument("--kinds", default="base,passthrough,passthrough1,tap,tapread,pynode",
                    help="which of them, comma-separated (base is always run)")
    a = ap.parse_args()
    kinds = ["base"] + [k for k in a.kinds.split(",") if k != "base"]
    runs = {k: [] for k in kinds}
    timed("tap", 100)
    for _ in range(a.repeat):  # interleaved, so load on the machine hits every kind alike
        for k in kinds:
            runs[k].append(timed(k, a.packets))
    base = statistics.median(runs["base"])
    for k in kinds:
        m = statistics.median(runs[k])
        versus = "the reader alone" if k == "tapread" else "%+.2f us/packet vs base" % ((m - base) / a.packets * 1e6)
        print("%-12s median %.3f s for %d packets = %.2f us/packet; %s  (runs: %s)" % (
            k, m, a.packets, m / a.packets * 1e6, versus, " ".join("%.3f" % r for r in runs[k])))


if __name__ == "__main__":
    main()
