"""mxr: load, check and run mxr dataflow graphs from Python.

    import mxr
    g = mxr.Graph.load("graphs/hand_ar.json", set={"cam.count": 300})
    spheres = g.tap("sphere.spheres")
    g.start()
    for packet in spheres:
        print(packet.seq, packet.value)
    g.wait()

A graph that does not load raises mxr.GraphError; its `problems` list each problem with
file, line, col, pointer, node and message. A run that fails raises mxr.Error. Nodes
written in Python are classes registered with mxr.register (see its help).
"""
from ._mxr import Context, Error, Graph, GraphError, Packet, Problem, Tap, describe, node_types, register

__all__ = ["Context", "Error", "Graph", "GraphError", "Packet", "Problem", "Tap", "describe", "node_types",
           "register"]
