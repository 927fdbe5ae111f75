"""``graingrasp grasp FOLDER --out DIR``: every input grasped, a killed run resumed without redoing
what was done, failures listed, and .npz files that the hand layer turns back into the vertices."""

import json
import os
import signal
import subprocess
import time

import numpy as np
import torch
import trimesh

from model.hand.asset import load_hand_asset
from model.hand.layer import HandLayer
from tests.conftest import run_cli
from tests.harness import REPO, graingrasp_cmd

FAST = ["--iterations", "40", "--directions", "2", "--workers", "1", "--threads", "1"]


def _inputs(folder, n=5):
    folder.mkdir()
    for i in range(n):
        trimesh.creation.box((0.04 + 0.01 * i, 0.05, 0.09)).export(folder / f"box{i}.stl")
    (folder / "notes.txt").write_text("not an input")
    return [f"box{i}" for i in range(n)]


def test_a_killed_batch_resumes_and_ends_with_every_result(tmp_path):
    names = _inputs(tmp_path / "in")
    out = tmp_path / "out"
    args = ["grasp", str(tmp_path / "in"), "--out", str(out), *FAST]
    proc = subprocess.Popen(
        graingrasp_cmd() + args, cwd=REPO, start_new_session=True, stdout=subprocess.PIPE, stderr=subprocess.PIPE
    )
    deadline = time.time() + 240
    while time.time() < deadline and not list(out.glob("box*.json")):
        time.sleep(0.2)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait(timeout=30)
    first = {p.name: p.stat().st_mtime_ns for p in out.glob("box*.json")}
    assert 1 <= len(first) < len(names), "the run was to be killed part-way"
    assert not list(out.glob("*.tmp")) or all(p.name.startswith(".") for p in out.glob("*.tmp"))
    r = run_cli(*args, timeout=600)
    assert r.returncode == 0, r.stderr
    assert f"{len(first)} already done" in r.stdout
    assert {p.stem for p in out.glob("box*.json")} == set(names)
    # What the killed run finished was not grasped again.
    assert all((out / n).stat().st_mtime_ns == t for n, t in first.items())
    summary = json.loads((out / "summary.json").read_text())
    assert summary["done"] == len(names) and summary["failed"] == 0 and summary["pending"] == 0
    assert [row["status"] for row in summary["rows"]] == ["done"] * len(names)
    assert (out / "summary.csv").read_text().count("\n") == len(names) + 1


def test_failures_are_listed_and_npz_files_reproduce_the_vertices(tmp_path):
    _inputs(tmp_path / "in", 2)
    (tmp_path / "in" / "broken.ply").write_text("not a mesh")
    out = tmp_path / "out"
    r = run_cli("grasp", str(tmp_path / "in" / "*.*"), "--out", str(out), "--format", "npz", "--n-grasps", "2", *FAST)
    assert r.returncode == 1, r.stderr  # one input has no result
    rows = {row["input"].rsplit("/", 1)[-1]: row for row in json.loads((out / "summary.json").read_text())["rows"]}
    assert rows["broken.ply"]["status"] == "failed" and "could not read" in rows["broken.ply"]["error"]
    assert rows["box0.stl"]["status"] == "done" and rows["box0.stl"]["result"] == "box0.npz"
    asset = load_hand_asset("builtin")
    layer = HandLayer(asset, dtype=torch.float64)
    with np.load(out / "box0.npz") as z:
        assert str(z["hand_model_hash"]) == asset.hash and str(z["side"]) == "right" and bool(z["flat_hand_mean"])
        k = len(z["global_orient"])
        assert z["hand_pose"].shape == (k, 45) and z["betas"].shape == (k, 10) and z["transl"].shape == (k, 3)
        v = layer(
            **{n: torch.as_tensor(z[n], dtype=torch.float64) for n in ("global_orient", "hand_pose", "betas", "transl")}
        ).vertices
        np.testing.assert_allclose(v.numpy(), z["vertices"], atol=1e-5)
    result = json.loads((out / "box0.json").read_text())
    np.testing.assert_allclose(result["vertices"], v[0].numpy(), atol=1e-5)
    r = run_cli("grasp", str(tmp_path / "nothing*"), "--out", str(out))
    assert r.returncode == 2 and "no .npy" in r.stderr
