"""The README's Python examples, run as written."""
import os
import pathlib
import re
import subprocess
import sys

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]


def readme_blocks():
    text = (ROOT / "README.md").read_text()
    section = text.split("\n## Python\n", 1)[1].split("\n## ", 1)[0]
    return re.findall(r"```python\n(.*?)```", section, re.S)


def run_block(code, cwd):
    # In a scratch folder whose graphs/ is the repository's: the example's outputs
    # (out/hand_ar.avi, ...) land there, not in the repository.
    (cwd / "graphs").symlink_to(ROOT / "graphs")
    env = dict(os.environ)
    paths = env.get("PYTHONPATH", "").split(os.pathsep)
    env["PYTHONPATH"] = os.pathsep.join(os.path.abspath(p) for p in paths if p)  # from another folder
    return subprocess.run([sys.executable, "-c", code], cwd=cwd, env=env, capture_output=True, text=True,
                          timeout=120)


def test_hand_ar_example_prints_each_hand_sphere(tmp_path):
    done = run_block(readme_blocks()[0], tmp_path)
    assert done.returncode == 0, done.stderr
    lines = done.stdout.splitlines()
    assert lines[-1] == "40 frames"
    spheres = [line.split(" ", 1) for line in lines[:-1]]
    assert len(spheres) >= 10  # the hand is in most frames after the foreground's 15 learning frames
    seqs = [int(seq) for seq, _ in spheres]
    assert seqs == sorted(seqs) and 15 <= seqs[0] and seqs[-1] < 40
    centre, radius = re.fullmatch(r"\[(.*)\] (\S+)", spheres[0][1]).groups()
    assert len(centre.split(",")) == 3 and 0 < float(radius) < 0.2
    assert (tmp_path / "out" / "hand_ar.avi").stat().st_size > 0


def test_plotting_example_saves_disparity_against_truth(tmp_path):
    pytest.importorskip("matplotlib", reason="python3-matplotlib is not installed (scripts/setup.sh leaves it out)")
    done = run_block(readme_blocks()[1], tmp_path)
    assert done.returncode == 0, done.stderr
    matched, error = re.fullmatch(r"(\d+)% matched, median error (\S+) px\n", done.stdout).groups()
    assert int(matched) > 50 and float(error) < 1
    assert (tmp_path / "disparity_vs_truth.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
