"""Nodes written in Python: registered with mxr.register, used as "py.<name>"."""
import numpy as np
import pytest

import mxr
from graphs import graph


@mxr.register
class Invert:
    """255 - mask, or `level` - mask"""
    type = "py.test_invert"
    inputs = {"mask": "mask"}
    outputs = {"mask": "mask"}
    params = {"level": ("int", 255, "what a pixel is subtracted from")}

    def open(self, params):
        self.level = params["level"]

    def process(self, ctx):
        ctx.emit("mask", (self.level - ctx.inputs["mask"].astype(np.int32)).clip(0, 255).astype(np.uint8))


@mxr.register
class FailsAtTwo:
    type = "py.test_fails_at_two"
    inputs = {"value": "mask"}
    outputs = {"value": "mask"}

    def process(self, ctx):
        if ctx.seq == 2:
            raise ValueError("no frame two, please")
        ctx.emit("value", ctx.inputs["value"])


def colour_invert_clean(py_type="py.test_invert", on_error=None, level=None):
    """test pattern -> extract.colour (C++) -> py node -> morph.open (C++)"""
    py_node = {"id": "inv", "type": py_type}
    if on_error:
        py_node["on_error"] = on_error
    if level is not None:
        py_node["params"] = {"level": level}
    return graph(
        [{"id": "src", "type": "source.test_pattern", "params": {"pattern": "ball", "width": 64, "height": 48, "count": 5}},
         {"id": "colour", "type": "extract.colour", "params": {"h_min": 0, "h_max": 179, "v_min": 100}},
         py_node,
         {"id": "clean", "type": "morph.open", "params": {"size": 3}}],
        [("src.image", "colour.image"), ("colour.mask", "inv.mask" if py_type == "py.test_invert" else "inv.value"),
         ("inv.mask" if py_type == "py.test_invert" else "inv.value", "clean.mask")])


def run_taps(g, *outputs):
    taps = [g.tap(o, capacity=16, policy="block") for o in outputs]
    g.start()
    got = {}
    for o, t in zip(outputs, taps):  # capacity holds the whole stream: read one after the other
        got[o] = list(t)
    return got


def test_python_node_between_two_cpp_nodes():
    g = mxr.Graph.from_json(colour_invert_clean())
    assert {n["id"]: n["partition"] for n in g.nodes}["inv"] == "python"  # its own partition
    got = run_taps(g, "colour.mask", "inv.mask", "clean.mask")
    assert g.wait(timeout=60) and g.state == "succeeded"
    assert [p.seq for p in got["inv.mask"]] == [p.seq for p in got["clean.mask"]] == list(range(5))
    for before, after in zip(got["colour.mask"], got["inv.mask"]):
        assert after.type == "mask" and after.value.dtype == np.uint8
        np.testing.assert_array_equal(after.value, 255 - before.value)
        assert after.capture == before.capture
    assert any(p.value.any() for p in got["clean.mask"])  # the C++ node after it saw the frames


def test_python_node_params_and_overrides():
    g = mxr.Graph.from_json(colour_invert_clean(level=100))
    got = run_taps(g, "colour.mask", "inv.mask")
    g.wait(timeout=60)
    for before, after in zip(got["colour.mask"], got["inv.mask"]):
        np.testing.assert_array_equal(after.value, np.where(before.value > 0, 0, 100))
    with pytest.raises(mxr.GraphError, match="level"):
        mxr.Graph.from_json(colour_invert_clean(level="high"))
    spec = mxr.describe("py.test_invert")
    assert spec["doc"] == Invert.__doc__
    assert [p["name"] for p in spec["params"]] == ["level"]


def test_exception_stops_the_run_with_node_and_seq():
    g = mxr.Graph.from_json(colour_invert_clean("py.test_fails_at_two"))
    g.start()
    with pytest.raises(mxr.Error) as info:
        g.wait(timeout=60)
    message = str(info.value)
    assert "inv" in message and "seq 2" in message and "ValueError: no frame two, please" in message
    assert g.state == "failed"


def test_exception_skips_with_on_error():
    g = mxr.Graph.from_json(colour_invert_clean("py.test_fails_at_two", on_error="skip"))
    got = run_taps(g, "inv.value")
    assert g.wait(timeout=60) and g.state == "succeeded"
    assert [p.seq for p in got["inv.value"]] == [0, 1, 3, 4]


def test_register_refuses_what_it_cannot_run():
    class BadName:
        type = "invert"
    with pytest.raises(ValueError, match="py.<name>"):
        mxr.register(BadName)

    class UnknownPort:
        type = "py.test_unknown_port"
        inputs = {"x": "no.such.type"}
    with pytest.raises(ValueError, match="no.such.type"):
        mxr.register(UnknownPort)

    class EmitsRig:
        type = "py.test_emits_rig"
        outputs = {"r": "rig"}
    with pytest.raises(ValueError, match="emit images.*markers or events"):
        mxr.register(EmitsRig)


@mxr.register
class MarkerAtBall:
    """one marker a frame, its centre and pose from the frame number (numpy values too)"""
    type = "py.test_marker_at_ball"
    inputs = {"image": "image.bgr8"}
    outputs = {"markers": "markers", "spheres": "spheres3d"}

    def process(self, ctx):
        n = ctx.seq
        corners = np.array([[0, 0], [10, 0], [10, 10], [0, 10]], np.float32) + n
        ctx.emit("markers", [{"id": n, "family": "tag36h11", "corners": corners, "centre": [5.0 + n, 5.0 + n],
                              "rotation": np.eye(3), "translation": [0, 0, 0.5 + n], "reprojection_error": 0.5}])
        ctx.emit("spheres", [{"centre": (0.0, 0.1, np.float32(1.5)), "radius": 0.05}])


@mxr.register
class BadSphere:
    type = "py.test_bad_sphere"
    inputs = {"image": "image.bgr8"}
    outputs = {"spheres": "spheres3d"}

    def process(self, ctx):
        ctx.emit("spheres", [{"centre": [0, 0], "radius": 0.05}])


def pattern_into(py_type):
    return graph([{"id": "src", "type": "source.test_pattern", "params": {"width": 32, "height": 24, "count": 3}},
                  {"id": "py", "type": py_type}], [("src.image", "py.image")])


def test_python_node_emits_markers_and_spheres():
    g = mxr.Graph.from_json(pattern_into("py.test_marker_at_ball"))
    got = run_taps(g, "py.markers", "py.spheres")
    assert g.wait(timeout=60) and g.state == "succeeded"
    assert [p.seq for p in got["py.markers"]] == [0, 1, 2]
    m = got["py.markers"][2].value[0]
    assert m["id"] == 2 and m["family"] == "tag36h11" and m["corners"][1] == [12.0, 2.0] and m["hamming"] == 0
    assert m["rotation"] == [[1, 0, 0], [0, 1, 0], [0, 0, 1]] and m["translation"] == [0, 0, 2.5]
    assert got["py.spheres"][0].value == [{"centre": [0.0, 0.1, 1.5], "radius": 0.05, "blob": -1}]


@mxr.register
class ReadOutputs:
    """emits on both outputs how many of them are read: 1 for markers, 2 for spheres"""
    type = "py.test_read_outputs"
    inputs = {"image": "image.bgr8"}
    outputs = {"markers": "markers", "spheres": "spheres3d"}

    def process(self, ctx):
        read = (1 if ctx.connected("markers") else 0) + (2 if ctx.connected("spheres") else 0)
        ctx.emit("markers", [{"id": read, "family": "tag36h11", "corners": [[0, 0], [1, 0], [1, 1], [0, 1]], "centre": [0.5, 0.5]}])
        ctx.emit("spheres", [{"centre": [0, 0, 1], "radius": float(read)}])


def test_python_node_is_told_which_outputs_are_read():
    g = mxr.Graph.from_json(pattern_into("py.test_read_outputs"))
    got = run_taps(g, "py.markers")
    assert g.wait(timeout=60) and g.state == "succeeded"
    assert [p.value[0]["id"] for p in got["py.markers"]] == [1, 1, 1]
    g = mxr.Graph.from_json(pattern_into("py.test_read_outputs"))
    got = run_taps(g, "py.markers", "py.spheres")
    assert g.wait(timeout=60) and g.state == "succeeded"
    assert [p.value[0]["id"] for p in got["py.markers"]] == [3, 3, 3]


@mxr.register
class AsksForNoSuchOutput:
    type = "py.test_asks_for_no_such_output"
    inputs = {"image": "image.bgr8"}
    outputs = {"markers": "markers"}

    def process(self, ctx):
        ctx.connected("mask")


def test_python_node_asking_about_an_output_it_lacks_stops_the_run_naming_it():
    g = mxr.Graph.from_json(pattern_into("py.test_asks_for_no_such_output"))
    g.start()
    with pytest.raises(mxr.Error) as info:
        g.wait(timeout=60)
    assert "'py'" in str(info.value) and "connected: no output 'mask'" in str(info.value)


def test_python_node_emitting_a_wrong_sphere_stops_the_run_naming_the_field():
    g = mxr.Graph.from_json(pattern_into("py.test_bad_sphere"))
    g.start()
    with pytest.raises(mxr.Error) as info:
        g.wait(timeout=60)
    message = str(info.value)
    assert "'py'" in message and "seq 0" in message
    assert "'spheres3d' at /0/centre: expected an array of 3 numbers, got [0,0]" in message
