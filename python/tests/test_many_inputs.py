"""examples/python/many_inputs.py: a folder of pairs and clips on a Dask LocalCluster of two
workers gives the same records as the sequential run."""
import json
import os
import shutil
import subprocess
import sys

import numpy as np
import pytest

from conftest import K

EXAMPLES = os.environ.get("MVFILTER_EXAMPLES",
                          os.path.join(os.path.dirname(__file__), "..", "..", "examples"))
SCRIPT = os.path.join(EXAMPLES, "python", "many_inputs.py")


def make_inputs(folder):
    """Two rendered pairs, and a clip of four frames of a sliding two-layer texture."""
    import cv2
    from test_select import layered_frames
    for name in ("pair_000", "pair_001"):
        source = os.path.join(EXAMPLES, "data", name)
        os.makedirs(folder / name)
        for f in ("a.jpg", "b.jpg", "K.txt"):
            shutil.copy(os.path.join(source, f), folder / name / f)
    clip = folder / "clip"
    os.makedirs(clip)
    for k, frame in enumerate(layered_frames(4)):
        cv2.imwrite(str(clip / f"frame_{k}.png"), frame)
    np.savetxt(clip / "K.txt", K)


def run(folder, out, *flags):
    ran = subprocess.run([sys.executable, SCRIPT, str(folder), str(out), *flags],
                         capture_output=True, text=True, timeout=300)
    assert ran.returncode == 0, ran.stderr
    with open(out) as f:
        return [json.loads(line) for line in f]


def test_a_local_cluster_gives_the_sequential_records(tmp_path):
    pytest.importorskip("dask.distributed")
    inputs = tmp_path / "inputs"
    make_inputs(inputs)
    sequential = run(inputs, tmp_path / "sequential.jsonl", "--sequential")
    distributed = run(inputs, tmp_path / "distributed.jsonl", "--workers", "2")
    assert [(r["input"], r.get("frame")) for r in sequential] == [
        ("clip", 0), ("clip", 1), ("clip", 2), ("clip", 3), ("pair_000", None), ("pair_001", None)]
    assert distributed == sequential
    for r in sequential:
        if r.get("reference", 0) is not None:
            assert r["status"] == "ok", r["input"]
            assert len(r["verdict"]) == r["N"] > 100
    assert sequential[0]["reference"] is None


def test_bad_input_exits_two(tmp_path):
    ran = subprocess.run([sys.executable, SCRIPT, str(tmp_path / "none"), str(tmp_path / "o")],
                         capture_output=True, text=True)
    assert ran.returncode == 2 and "no such folder" in ran.stderr
    ran = subprocess.run([sys.executable, SCRIPT, str(tmp_path), str(tmp_path / "o")],
                         capture_output=True, text=True)
    assert ran.returncode == 2 and "no pair folder and no clip" in ran.stderr
