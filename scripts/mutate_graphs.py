#!/usr/bin/env python3
"""Mutation fuzzing of graphrun as a user meets it, end to end.

  scripts/mutate_graphs.py [--files N] [--run-every K] [--seed S] [--graphrun PATH]

Copies of graphs/*.json are mutated (bytes flipped, spans cut or repeated, JSON values
replaced by null / true / -1 / 1e308 / huge numbers / huge strings / deep nesting, keys
dropped) and given to `graphrun validate`; every K-th one also to `graphrun run --frames 3`.
Each call has a timeout: --timeout, or for `run` four times what the unmutated graph takes
when that is longer (the eval graphs match full-size stereo pairs). A finding is a signal (crash), a timeout (hang), or a message
without a location: for an invalid graph (exit 2) every stderr line must start with
`FILE:LINE:COL: ` or `--set `; a runtime failure (exit 1) must name the graph file. Each
finding is kept under the scratch folder with its stderr; the script exits 1 if any.

The in-process harnesses in fuzz/ go deeper and faster; this script also covers the
graphrun process itself (argument handling, opening and running nodes, exit codes).
"""
import argparse
import json
import os
import random
import re
import shutil
import subprocess
import sys
import tempfile
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

REPLACEMENTS = [None, True, False, -1, 0, 1e308, -1e308, 2**63, -(2**63) - 1, 2**64,
                "", "x" * 100000, [], {}, "../../", "%s%s%n", 0.5]


def paths(value, prefix=()):
    """Every (path, value) inside a parsed JSON value."""
    yield prefix, value
    if isinstance(value, dict):
        for k, v in value.items():
            yield from paths(v, prefix + (k,))
    elif isinstance(value, list):
        for i, v in enumerate(value):
            yield from paths(v, prefix + (i,))


def set_at(doc, path, value):
    if not path:
        return value
    parent = doc
    for p in path[:-1]:
        parent = parent[p]
    parent[path[-1]] = value
    return doc


def deep(n):
    return "[" * n + "]" * n if random.random() < 0.5 else '{"a":' * n + "1" + "}" * n


def mutate_text(text):
    b = bytearray(text.encode())
    kind = random.randrange(6)
    i = random.randrange(len(b))
    j = min(len(b), i + random.randint(1, 64))
    if kind == 0:  # flip bytes
        for _ in range(random.randint(1, 4)):
            b[random.randrange(len(b))] ^= 1 << random.randrange(8)
    elif kind == 1:  # cut a span
        del b[i:j]
    elif kind == 2:  # repeat a span
        b[j:j] = b[i:j] * random.randint(1, 4)
    elif kind == 3:  # a number with a huge exponent or many digits
        b[i:i] = random.choice([b"628.11e30858", b"1e-99999", b"9" * 400, b"-0.0e+400"])
    elif kind == 4:  # a byte that is not UTF-8 or is a control character
        b[i] = random.choice([0x00, 0x01, 0x0A, 0x80, 0xC3, 0xFF])
    else:  # deep nesting spliced in
        b[i:i] = deep(random.choice([10, 1000, 100000])).encode()
    return bytes(b)


def mutate_json(text):
    doc = json.loads(text)
    all_paths = [p for p, _ in paths(doc)]
    for _ in range(random.randint(1, 3)):
        path = random.choice(all_paths)
        r = random.random()
        try:
            if r < 0.15 and path:  # drop a key or element
                parent = doc
                for p in path[:-1]:
                    parent = parent[p]
                del parent[path[-1]]
            elif r < 0.25:
                doc = set_at(doc, path, json.loads(deep(random.choice([50, 600, 5000]))))
            else:
                doc = set_at(doc, path, random.choice(REPLACEMENTS))
        except (KeyError, IndexError, TypeError, RecursionError):
            pass
        all_paths = [p for p, _ in paths(doc)] if random.random() < 0.5 else all_paths
    try:
        return json.dumps(doc, indent=random.choice([None, 2])).encode()
    except RecursionError:
        return text.encode()


LOCATED = re.compile(r"^(\S+:\d+:\d+: |--set )")


def judge(cmd, rc, err, graph):
    """What is wrong with one graphrun result, or None."""
    if rc == "timeout":
        return "hang (timeout)"
    if rc < 0:
        return f"killed by signal {-rc}"
    if rc not in (0, 1, 2):
        return f"exit {rc}"
    lines = [l for l in err.splitlines() if l.strip()]
    if rc == 2:
        if not lines:
            return "exit 2 with no message"
        bad = [l for l in lines if not LOCATED.match(l)]
        if bad:
            return "message without file:line:col: " + bad[0][:200]
    if rc == 1:
        if cmd == "validate":
            return "validate exits 1: " + (lines[0][:200] if lines else "(no message)")
        if not any(graph in l for l in lines):
            return "runtime failure that does not name the graph: " + (lines[0][:200] if lines else "")
    return None


def call(graphrun, args, cwd, timeout):
    try:
        p = subprocess.run([graphrun] + args, cwd=cwd, capture_output=True, timeout=timeout)
        return p.returncode, p.stderr.decode(errors="replace")
    except subprocess.TimeoutExpired:
        return "timeout", ""


def run_baseline(graphrun, name, folder, text, work, timeout):
    """Seconds `run --frames 3` takes on the unmutated graph."""
    graph = os.path.join(work, folder, "baseline_" + name)
    with open(graph, "w") as fh:
        fh.write(text)
    start = time.monotonic()
    rc, err = call(graphrun, ["run", graph, "--frames", "3", "--quiet"], work, 10 * timeout)
    seconds = time.monotonic() - start
    os.remove(graph)
    if rc != 0:  # its mutants then reach no further than this failure
        print(f"note: unmutated {folder}/{name} does not run (exit {rc}): {err.strip()[:200]}", flush=True)
    return seconds


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--files", type=int, default=1500)
    ap.add_argument("--run-every", type=int, default=4)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--timeout", type=float, default=20)
    ap.add_argument("--graphrun", default=os.path.join(ROOT, "build/bin/graphrun"))
    ap.add_argument("--keep", default=None, help="folder for findings (default: a temp folder)")
    a = ap.parse_args()
    random.seed(a.seed)

    seeds = []  # (name, folder in the repo, text)
    for d in ("graphs", "graphs/eval"):
        for f in sorted(os.listdir(os.path.join(ROOT, d))):
            if f.endswith(".json"):
                with open(os.path.join(ROOT, d, f)) as fh:
                    seeds.append((f, d, fh.read()))
    # Input paths are relative to the graph file (graphs/ names ../../shared/data/...): each
    # mutant is written in its original's folder of a scratch copy of the tree's layout, next
    # to a link to ../shared; graphrun runs in its root, where output paths (out/) land.
    scratch = tempfile.mkdtemp(prefix="mxr_mutate_")
    work = os.path.join(scratch, "repo")
    for d in ("graphs", "graphs/eval"):
        os.makedirs(os.path.join(work, d))
    shared = os.path.join(ROOT, "..", "shared")
    if os.path.isdir(shared):
        os.symlink(os.path.realpath(shared), os.path.join(scratch, "shared"))
    keep = a.keep or os.path.join(scratch, "findings")
    os.makedirs(keep, exist_ok=True)

    run_timeout = {name: max(a.timeout, 4 * run_baseline(a.graphrun, name, folder, text, work, a.timeout))
                   for name, folder, text in seeds}
    findings = 0
    for n in range(a.files):
        name, folder, text = random.choice(seeds)
        data = mutate_json(text) if random.random() < 0.5 else mutate_text(text)
        graph = os.path.join(work, folder, f"g{n}.json")
        with open(graph, "wb") as fh:
            fh.write(data)
        runs = [["validate", graph]]
        if n % a.run_every == 0:
            runs.append(["run", graph, "--frames", "3", "--quiet"])
        for args in runs:
            rc, err = call(a.graphrun, args, work, run_timeout[name] if args[0] == "run" else a.timeout)
            verdict = judge(args[0], rc, err, graph)
            if verdict:
                findings += 1
                base = os.path.join(keep, f"{args[0]}_{n}_{name}")
                shutil.copy(graph, base)
                with open(base + ".stderr", "w") as fh:
                    fh.write(f"{verdict}\n{' '.join(args)}\n{err}")
                print(f"{args[0]}: {verdict}\n  kept as {base}", flush=True)
        os.remove(graph)
        shutil.rmtree(os.path.join(work, "out"), ignore_errors=True)
    print(f"{a.files} files from {len(seeds)} graphs, seed {a.seed}: {findings} findings"
          + (f" (in {keep})" if findings else ""))
    if not findings:
        shutil.rmtree(scratch, ignore_errors=True)
    return 1 if findings else 0


if __name__ == "__main__":
    sys.exit(main())
