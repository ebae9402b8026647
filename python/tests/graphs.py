"""Small graph documents for the tests, built as dicts."""


def graph(nodes, edges, threads=2):
    return {"format": "mxr.graph", "version": 1, "name": "py_test",
            "partitions": {"vision": {"threads": threads}},
            "nodes": [dict(n, partition="vision") for n in nodes],
            "edges": [{"from": a, "to": b} for a, b in edges]}


def pattern(count=5, width=64, height=48, fps=0, pattern="ball"):
    """source.test_pattern -> sink.null"""
    return graph([{"id": "src", "type": "source.test_pattern",
                   "params": {"pattern": pattern, "width": width, "height": height, "count": count, "fps": fps}},
                  {"id": "out", "type": "sink.null"}],
                 [("src.image", "out.in")])


def pushed(type_, capacity=4, policy="block"):
    """source.push -> sink.null"""
    return graph([{"id": "in", "type": "source.push", "params": {"type": type_, "capacity": capacity, "policy": policy}},
                  {"id": "out", "type": "sink.null"}],
                 [("in.out", "out.in")])
