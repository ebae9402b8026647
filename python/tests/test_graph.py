"""Loading and checking graphs from Python: the loader's own checks and messages."""
import json

import pytest

import mxr


def pattern_graph(**params):
    """A two-node graph: a small test pattern written by sink.image."""
    return {
        "format": "mxr.graph",
        "version": 1,
        "name": "py_pattern",
        "partitions": {"vision": {"threads": 1}},
        "nodes": [
            {"id": "src", "type": "source.test_pattern", "partition": "vision",
             "params": {"pattern": "ball", "width": 64, "height": 48, "count": 5, **params}},
            {"id": "out", "type": "sink.image", "partition": "vision",
             "params": {"path": "out/py_pattern_%03d.png"}},
        ],
        "edges": [{"from": "src.image", "to": "out.image"}],
    }


def test_load_shipped_graph_with_overrides():
    g = mxr.Graph.load("graphs/hand_ar.json", set={"cam.count": 7})
    assert g.name == "hand_ar"
    assert g.file == "graphs/hand_ar.json"
    cam = next(n for n in g.nodes if n["id"] == "cam")
    assert cam == {"id": "cam", "type": "source.synthetic_ar", "partition": "vision"}
    cam_doc = next(n for n in g.document["nodes"] if n["id"] == "cam")
    assert cam_doc["params"]["count"] == 7


def test_from_json_dict_and_text_agree():
    doc = pattern_graph()
    a = mxr.Graph.from_json(doc)
    b = mxr.Graph.from_json(json.dumps(doc), file="pattern.json")
    assert [n["id"] for n in a.nodes] == [n["id"] for n in b.nodes] == ["src", "out"]
    assert b.file == "pattern.json"


def test_every_problem_is_reported_with_its_place():
    doc = pattern_graph(width=-3, colour_of_ball="red")
    with pytest.raises(mxr.GraphError) as info:
        mxr.Graph.from_json(doc, file="bad.json")
    problems = info.value.problems
    assert len(problems) == 2
    by_pointer = {p.pointer: p for p in problems}
    assert set(by_pointer) == {"/nodes/0/params/width", "/nodes/0/params/colour_of_ball"}
    for p in problems:
        assert p.file == "bad.json"
        assert p.node == "src"
        assert p.line > 0 and p.col > 0
        assert str(p).startswith("bad.json:%d:%d: " % (p.line, p.col))
        assert str(p) in str(info.value)  # str(e) shows them all
    assert isinstance(info.value, mxr.Error)


def test_syntax_error_located_in_the_text():
    with pytest.raises(mxr.GraphError) as info:
        mxr.Graph.from_json('{"format": "mxr.graph",\n  "version": 1,,\n}', file="t.json")
    (p,) = info.value.problems
    assert (p.line, p.col) == (2, 16)  # the second comma
    assert "parse error" in p.message


def test_set_value_keeps_its_python_type():
    # the string "64" is not the number 64: width must be an integer
    with pytest.raises(mxr.GraphError) as info:
        mxr.Graph.from_json(pattern_graph(), set={"src.width": "64"})
    (p,) = info.value.problems
    assert p.node == "src" and p.line == 0
    assert mxr.Graph.from_json(pattern_graph(), set={"src.width": 32}).document["nodes"][0]["params"]["width"] == 32


def test_set_naming_no_node_is_an_error():
    with pytest.raises(mxr.GraphError, match="nosuch"):
        mxr.Graph.load("graphs/test_pattern.json", set={"nosuch.count": 1})


def test_missing_file():
    with pytest.raises(mxr.GraphError, match="cannot open graph file") as info:
        mxr.Graph.load("graphs/does_not_exist.json")
    (p,) = info.value.problems
    assert p.file == "graphs/does_not_exist.json" and p.line == 0


def test_document_that_is_not_json_values():
    with pytest.raises(TypeError, match="/nodes/0/params/width"):
        mxr.Graph.from_json(pattern_graph(width=object()))


def test_node_types_match_describe():
    types = {t["type"]: t for t in mxr.node_types()}
    assert "stereo.block_match" in types and "source.test_pattern" in types
    bm = mxr.describe("stereo.block_match")
    assert bm == types["stereo.block_match"]
    assert {p["name"] for p in bm["params"]} >= {"num_disparities", "block_size"}
    with pytest.raises(KeyError, match="no.such"):
        mxr.describe("no.such")
