"""Running graphs from Python: taps, push, stop, Ctrl-C, failures, stats, memory."""
import gc
import os
import signal
import threading
import time
import tracemalloc

import numpy as np
import pytest

import mxr
from graphs import graph, pattern, pushed


def read_pgm(path):
    with open(path, "rb") as f:
        data = f.read()
    magic, w, h, maxval, pixels = data.split(maxsplit=4)
    assert magic == b"P5" and int(maxval) == 255
    return np.frombuffer(pixels, np.uint8).reshape(int(h), int(w))


def read_pfm(path):
    with open(path, "rb") as f:
        magic, size, scale = f.readline(), f.readline(), f.readline()
        assert magic.strip() == b"Pf" and float(scale) < 0  # 1 channel, little-endian
        w, h = map(int, size.split())
        return np.fromfile(f, "<f4").reshape(h, w)[::-1]  # rows bottom to top


def stereo_to_files(tmp_path, count):
    """The synthetic rig's disparity (block matching) and ball mask, each written by sink.image."""
    return graph(
        [{"id": "cam", "type": "source.synthetic_stereo", "params": {"width": 160, "height": 120, "count": count}},
         {"id": "bm", "type": "stereo.block_match", "params": {"num_disparities": 32, "block_size": 9}},
         {"id": "colour", "type": "extract.colour", "params": {"h_min": 50, "h_max": 70, "s_min": 100, "v_min": 60}},
         {"id": "dfiles", "type": "sink.image", "params": {"path": str(tmp_path / "d_%03d.pfm")}},
         {"id": "mfiles", "type": "sink.image", "params": {"path": str(tmp_path / "m_%03d.pgm")}}],
        [("cam.left", "bm.left"), ("cam.right", "bm.right"), ("cam.left", "colour.image"),
         ("bm.disparity", "dfiles.image"), ("colour.mask", "mfiles.image")])


def test_taps_give_the_pixels_sink_image_writes(tmp_path):
    g = mxr.Graph.from_json(stereo_to_files(tmp_path, 6))
    disparity = g.tap("bm.disparity", capacity=2, policy="block")
    mask = g.tap("colour.mask", capacity=2, policy="block")
    got = {}
    readers = [threading.Thread(target=lambda t=t: got.__setitem__(t.output, list(t))) for t in (disparity, mask)]
    g.start()
    for r in readers:
        r.start()
    assert g.wait(timeout=60)
    for r in readers:
        r.join(timeout=10)
    assert g.state == "succeeded"
    assert [p.seq for p in got["bm.disparity"]] == list(range(6))
    assert [p.seq for p in got["colour.mask"]] == list(range(6))
    for p in got["bm.disparity"]:
        assert p.type == "disparity" and p.value.dtype == np.float32 and p.value.shape == (120, 160)
        np.testing.assert_array_equal(p.value, read_pfm(tmp_path / ("d_%03d.pfm" % p.seq)))  # NaN == NaN here
        assert np.isfinite(p.value).any()
    for p in got["colour.mask"]:
        assert p.type == "mask" and p.value.dtype == np.uint8 and p.value.shape == (120, 160)
        np.testing.assert_array_equal(p.value, read_pgm(tmp_path / ("m_%03d.pgm" % p.seq)))
        assert p.value.any()  # the ball is in view


def test_tap_arrays_share_the_packets_memory():
    g = mxr.Graph.from_json(pattern(count=3))
    a, b = g.tap("src.image", policy="block"), g.tap("src.image", policy="block")
    g.start()
    pa, pb = list(a), list(b)
    g.wait(timeout=30)
    assert len(pa) == len(pb) == 3
    for x, y in zip(pa, pb):
        assert x.value.shape == (48, 64, 3) and x.value.dtype == np.uint8
        address = x.value.__array_interface__["data"][0]
        assert address == x.data_address  # the C++ packet's pixels, not a copy
        assert address == y.value.__array_interface__["data"][0]  # fan-out shares one value
        assert not x.value.flags.writeable
        with pytest.raises(ValueError):
            x.value[0, 0, 0] = 1
    # The arrays keep their packets alive past the graph's end.
    first = pa[0].value.copy()
    del g, a, b, pb
    gc.collect()
    np.testing.assert_array_equal(pa[0].value, first)


def test_run_with_frames_and_stats():
    g = mxr.Graph.from_json(pattern(count=100))
    g.run(frames=7)
    assert g.state == "succeeded"
    stats = g.stats()
    assert stats["frames"] == 7
    assert set(stats["nodes"]) == {"src", "out"}
    assert stats["nodes"]["src"]["fired"] >= 7


def test_values_as_python_objects():
    # source.synthetic_stereo's truth: the ball as spheres3d, one per frame (hand_ar's
    # spheres are the README example's test).
    g = mxr.Graph.from_json(graph([{"id": "cam", "type": "source.synthetic_stereo",
                                    "params": {"count": 8, "width": 64, "height": 48}},
                                   {"id": "out", "type": "sink.null"}],
                                  [("cam.left", "out.in")]))
    truth = g.tap("cam.truth", capacity=16, policy="block")
    g.start()
    packets = list(truth)
    g.wait(timeout=120)
    assert [p.seq for p in packets] == list(range(8))
    assert all(p.type == "spheres3d" and isinstance(p.value, list) and len(p.value) == 1 for p in packets)
    sphere = packets[0].value[0]
    assert set(sphere) >= {"centre", "radius"} and len(sphere["centre"]) == 3
    assert sphere["radius"] == pytest.approx(0.07)  # the source's ball_radius
    assert all(p.capture > 0 for p in packets)


def test_stop_from_another_thread():
    g = mxr.Graph.from_json(pattern(count=-1, fps=200))
    g.start()
    threading.Timer(0.3, g.stop).start()
    assert g.wait(timeout=30)
    assert g.state == "succeeded"
    assert 0 < g.stats()["frames"]


def test_ctrl_c_stops_run_cleanly():
    g = mxr.Graph.from_json(pattern(count=-1, fps=200))
    threading.Timer(0.3, os.kill, (os.getpid(), signal.SIGINT)).start()
    with pytest.raises(KeyboardInterrupt):
        g.run()
    assert g.state == "succeeded"  # stopped and drained, not abandoned


def test_push_round_trip_and_end_stream():
    g = mxr.Graph.from_json(pushed("mask"))
    t = g.tap("in.out", capacity=8, policy="block")
    g.start()
    frames = [np.full((24, 32), i, np.uint8) for i in range(5)]
    for f in frames:
        assert g.push("in", f)
    g.end_stream("in")
    got = list(t)
    assert g.wait(timeout=30)
    assert [p.seq for p in got] == list(range(5))
    for f, p in zip(frames, got):
        np.testing.assert_array_equal(p.value, f)


def test_push_spheres_and_events_as_a_tap_gives_them():
    g = mxr.Graph.from_json(graph(
        [{"id": "s", "type": "source.push", "params": {"type": "spheres3d"}},
         {"id": "e", "type": "source.push", "params": {"type": "events"}},
         {"id": "out", "type": "sink.null"}, {"id": "out2", "type": "sink.null"}],
        [("s.out", "out.in"), ("e.out", "out2.in")]))
    spheres, events = g.tap("s.out", capacity=8, policy="block"), g.tap("e.out", capacity=8, policy="block")
    g.start()
    pushed_spheres = [[{"centre": [0.1 * i, 0.0, 0.5], "radius": 0.04, "blob": i}] for i in range(3)]
    for s in pushed_spheres:
        assert g.push("s", s)
    assert g.push("s", [{"centre": np.array([1.0, 2.0, 3.0]), "radius": np.float64(0.5)}])
    assert g.push("e", [{"kind": "enter", "object": "cube", "sphere": 0, "distance": -0.01}])
    g.end_stream("s")
    g.end_stream("e")
    got = list(spheres)
    assert [p.value for p in got[:3]] == pushed_spheres
    assert got[3].value == [{"centre": [1.0, 2.0, 3.0], "radius": 0.5, "blob": -1}]
    assert [p.value for p in events] == [[{"kind": "enter", "object": "cube", "sphere": 0, "distance": -0.01}]]
    assert g.wait(timeout=30)


def test_push_a_wrong_struct_value_names_the_field():
    g = mxr.Graph.from_json(pushed("markers"))
    g.start()
    with pytest.raises(mxr.Error, match=r"push into 'in': 'markers' at /0: missing field \"corners\""):
        g.push("in", [{"id": 1, "family": "tag36h11", "centre": [0, 0]}])
    with pytest.raises(mxr.Error, match=r"'markers' at /0/id: expected an integer, got \"one\""):
        g.push("in", [{"id": "one"}])
    with pytest.raises(TypeError, match="is not a JSON value"):
        g.push("in", [{"id": object()}])
    g.stop()
    g.wait(timeout=30)


def test_push_back_pressure_times_out():
    # A block inbox of one behind a block tap nobody reads: the graph holds back, so a
    # push finds no room.
    g = mxr.Graph.from_json(pushed("int", capacity=1))
    t = g.tap("in.out", capacity=1, policy="block")
    g.start()
    results = [g.push("in", i, timeout=0.3) for i in range(4)]
    assert results[0] and not results[-1]
    t.close()
    g.stop()
    assert g.wait(timeout=30)


def test_push_wrong_format_says_so():
    g = mxr.Graph.from_json(pushed("image.bgr8"))
    g.start()
    with pytest.raises(mxr.Error, match="CV_8UC1.*image.bgr8|image.bgr8.*CV_8UC3"):
        g.push("in", np.zeros((24, 32), np.uint8))
    with pytest.raises(TypeError, match="numeric dtype"):
        g.push("in", np.zeros((24,), np.uint8))
    with pytest.raises(mxr.Error, match="no source.push node 'nope'"):
        g.push("nope", np.zeros((24, 32, 3), np.uint8))
    g.stop()
    g.wait(timeout=30)


def test_node_failure_names_node_and_seq(tmp_path):
    # sink.video keeps its first frame's size: a smaller second frame fails the run.
    g = mxr.Graph.from_json(graph(
        [{"id": "in", "type": "source.push", "params": {"type": "image.bgr8"}},
         {"id": "video", "type": "sink.video", "params": {"path": str(tmp_path / "v.avi")}}],
        [("in.out", "video.image")]))
    g.start()
    g.push("in", np.zeros((48, 64, 3), np.uint8))
    g.push("in", np.zeros((24, 32, 3), np.uint8))
    g.end_stream("in")
    with pytest.raises(mxr.Error, match=r"video.*seq 1|seq 1.*video") as info:
        g.wait(timeout=30)
    assert g.state == "failed"
    assert "sink.video" in str(info.value)


def test_misuse_is_an_error():
    g = mxr.Graph.from_json(pattern())
    with pytest.raises(mxr.Error, match="no output 'nope'.*it has image"):
        g.tap("src.nope")
    with pytest.raises(mxr.Error, match="got \"nosuch.x\""):
        g.tap("nosuch.x")
    with pytest.raises(ValueError, match="policy"):
        g.tap("src.image", policy="sometimes")
    t = g.tap("src.image")
    with pytest.raises(mxr.Error, match="has not started"):
        next(t)
    with pytest.raises(mxr.Error, match="has not started"):
        g.stats()
    g.run()
    with pytest.raises(mxr.Error, match="before the run"):
        g.tap("src.image")
    with pytest.raises(mxr.Error, match="runs once"):
        g.run()


def test_validate_opens_every_node(tmp_path):
    ok = graph([{"id": "files", "type": "source.images", "params": {"pattern": str(tmp_path / "*.png")}},
                {"id": "out", "type": "sink.null"}], [("files.image", "out.in")])
    with pytest.raises(mxr.Error, match="files"):
        mxr.Graph.from_json(ok).validate()  # no file matches
    mxr.Graph.from_json(pattern()).validate()


def test_no_leak_over_ten_thousand_packets():
    def run(count):
        g = mxr.Graph.from_json(pattern(count=count, width=32, height=32))
        t = g.tap("src.image", capacity=64, policy="block")
        g.start()
        n = sum(1 for p in t if p.value.shape == (32, 32, 3))
        assert g.wait(timeout=120)
        return n

    def rss_kb():
        with open("/proc/self/status") as f:
            return next(int(line.split()[1]) for line in f if line.startswith("VmRSS:"))

    run(1000)  # warm up: pools, numpy, pybind11's type caches
    gc.collect()
    tracemalloc.start()
    before_py, before_rss = tracemalloc.get_traced_memory()[0], rss_kb()
    assert run(10_000) == 10_000
    gc.collect()
    after_py, after_rss = tracemalloc.get_traced_memory()[0], rss_kb()
    tracemalloc.stop()
    print("10^4 packets: Python heap %+d B, RSS %+d kB" % (after_py - before_py, after_rss - before_rss))
    # A packet kept per frame would hold its 3 KB of pixels (the source's pool cannot reuse
    # them) and its Python objects: 10^4 of them are > 30 MB, and > 1 MB of Python objects.
    assert after_py - before_py < 64 * 1024
    assert after_rss - before_rss < 8 * 1024
