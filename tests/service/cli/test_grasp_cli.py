"""``graingrasp grasp`` as a user runs it: mesh and .npy inputs, result.json, hand OBJ, bad input."""

import json

import numpy as np
import torch
import trimesh

from model.hand.asset import load_hand_asset
from model.hand.layer import HandLayer
from tests.conftest import run_cli

FAST = ["--iterations", "15", "--directions", "2"]


def test_grasp_mesh_writes_result_and_obj(tmp_path):
    mesh = trimesh.creation.box((60.0, 45.0, 110.0))  # millimetres
    src = tmp_path / "box.stl"
    mesh.export(src)
    out, obj = tmp_path / "r.json", tmp_path / "hand.obj"
    r = run_cli("grasp", str(src), *FAST, "--units", "mm", "--out", str(out), "--hand-obj", str(obj))
    assert r.returncode == 0, r.stderr
    res = json.loads(out.read_text())
    asset = load_hand_asset("builtin")
    assert res["hand_model"] == {"name": "builtin", "hash": asset.hash}
    assert res["units"] == "mm" and res["mano_units"] == "m"
    # The default map is a CVAE sample (shipped weights); DCoG ran with the fingers it touches.
    assert len(res["contact_map"]["labels"]) == 3000 and res["contact_map"]["source"] == "cvae"
    assert isinstance(res["notes"], list)
    assert len(res["candidates"]) == 2 and res["candidates"][0]["mano"] == res["mano"]
    assert {"total_s", "optimize_s"} <= set(res["timings"])
    assert len(res["mano"]["hand_pose"]) == 45 and len(res["mano"]["betas"]) == 10
    # The OBJ (millimetres) is what the MANO parameters (metres) give through the hand layer.
    hand = trimesh.load(obj, process=False)
    layer = HandLayer(asset, dtype=torch.float64)
    m = {k: torch.tensor(v, dtype=torch.float64)[None] for k, v in res["mano"].items()}
    v = layer(**m).vertices[0].numpy() * 1000
    np.testing.assert_allclose(np.asarray(hand.vertices), v, atol=1e-3)
    # The hand is near the object (inside its 20 cm neighbourhood), not somewhere else.
    assert np.linalg.norm(v.mean(0) - mesh.centroid) < 200


def test_grasp_with_geometric_maps_and_no_classifier(tmp_path):
    pts, _ = trimesh.sample.sample_surface(trimesh.creation.box((0.06, 0.05, 0.1)), 1000, seed=0)
    np.save(tmp_path / "cloud.npy", np.asarray(pts, dtype=np.float32))
    out = tmp_path / "r.json"
    r = run_cli("grasp", str(tmp_path / "cloud.npy"), "--maps", "geometric", "--classifier", "none", *FAST,
                "--out", str(out))  # fmt: skip
    assert r.returncode == 0, r.stderr
    res = json.loads(out.read_text())
    assert res["contact_map"]["source"] == "geometric" and res["candidates"][0]["energies"]["net"] == 0
    assert any("E_net is off" in n for n in res["notes"])


def test_grasp_npy_with_contact_map_and_weights(tmp_path):
    pts, _ = trimesh.sample.sample_surface(trimesh.creation.icosphere(radius=0.035), 800, seed=0)
    np.save(tmp_path / "cloud.npy", np.asarray(pts, dtype=np.float32))
    lab = np.zeros(800, dtype=np.int64)
    lab[np.argsort(pts[:, 0])[:40]] = 1
    for c, k in zip(range(2, 6), range(4), strict=True):
        lab[np.argsort(-pts[:, 0] + 0.01 * k * pts[:, 2])[40 * k : 40 * k + 30]] = c
    np.save(tmp_path / "labels.npy", lab)
    out = tmp_path / "r.json"
    r = run_cli(
        "grasp", str(tmp_path / "cloud.npy"), "--contact-map", str(tmp_path / "labels.npy"),
        "--finger-weights", "1,1,1,1,0", *FAST, "--out", str(out),
    )  # fmt: skip
    assert r.returncode == 0, r.stderr
    res = json.loads(out.read_text())
    assert res["contact_map"]["source"] == "given"
    assert res["contact_map"]["labels"] == lab.tolist()


def test_grasp_bad_inputs_are_one_line_errors(tmp_path):
    bad = tmp_path / "nan.npy"
    arr = np.random.default_rng(0).normal(size=(200, 3))
    arr[3, 1] = np.nan
    np.save(bad, arr)
    np.save(tmp_path / "ok.npy", np.random.default_rng(0).normal(size=(200, 3)) * 0.03)
    np.save(tmp_path / "short.npy", np.zeros(10, dtype=np.int64))
    (tmp_path / "junk.obj").write_text("this is not a mesh\n")
    cases = [
        ([str(bad)], "NaN"),
        ([str(tmp_path / "ok.npy"), "--contact-map", str(tmp_path / "short.npy")], "10 labels"),
        ([str(tmp_path / "ok.npy"), "--finger-weights", "1,1"], "5 values"),
        ([str(tmp_path / "ok.npy"), "--finger-weights", "0,0,0,0,0"], "all zero"),
        ([str(tmp_path / "missing.ply")], "not found"),
        ([str(tmp_path / "junk.obj")], "obj"),
    ]
    for args, words in cases:
        r = run_cli("grasp", *args, *FAST, "--out", str(tmp_path / "x.json"))
        assert r.returncode == 2, (args, r.stderr)
        lines = r.stderr.strip().splitlines()
        assert len(lines) == 1 and words in lines[0], (args, r.stderr)
    assert not (tmp_path / "x.json").exists()
