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
    assert res["hand_model"] == {"name": "builtin", "hash": asset.hash, "side": "right"}
    assert res["units"] == "mm" and res["mano_units"] == "m"
    # A whole mesh's default map is the geometric proposer's (model/map_choice.py), and a note says so.
    assert len(res["contact_map"]["labels"]) == 3000 and res["contact_map"]["source"] == "geometric"
    assert any(n.startswith("maps: the geometric proposer") for n in res["notes"])
    assert isinstance(res["notes"], list)
    # Two directions a map; a second map where the first gave no natural grasp, and a note then.
    maps = 2 if any("a second map was drawn" in n for n in res["notes"]) else 1
    assert len(res["candidates"]) == 2 * maps and res["candidates"][0]["mano"] == res["mano"]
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
    r = run_cli(
        "grasp", str(tmp_path / "cloud.npy"), "--maps", "geometric", "--classifier", "none", *FAST, "--out", str(out)
    )
    assert r.returncode == 0, r.stderr
    res = json.loads(out.read_text())
    assert res["contact_map"]["source"] == "geometric" and res["candidates"][0]["energies"]["net"] == 0
    assert res["candidates"][0]["classifier_probability"] is None  # no classifier: no probability
    assert res["candidates"][0]["hold_probability"] is None
    assert any("the answer is DCoG's" in n for n in res["notes"])  # and DCoG's own rule chose the answer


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
        "grasp",
        str(tmp_path / "cloud.npy"),
        "--contact-map",
        str(tmp_path / "labels.npy"),
        "--finger-weights",
        "1,1,1,1,0",
        *FAST,
        "--out",
        str(out),
    )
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


def test_server_mode_writes_the_same_file(tmp_path, start_service):
    """--server runs the job on a service through the client; the output has the same fields, the
    same contact map (same weights, same seed, the mesh sampled the same way) and a hand OBJ."""
    s = start_service(grpc=False)
    src = tmp_path / "box.stl"
    trimesh.creation.box((60.0, 45.0, 110.0)).export(src)
    common = [str(src), *FAST, "--units", "mm", "--seed", "4"]
    local, remote = tmp_path / "local.json", tmp_path / "remote.json"
    assert run_cli("grasp", *common, "--out", str(local)).returncode == 0
    r = run_cli("grasp", *common, "--server", s.base, "--out", str(remote), "--hand-obj", str(tmp_path / "h.obj"))
    assert r.returncode == 0, r.stderr
    a, b = json.loads(local.read_text()), json.loads(remote.read_text())
    assert set(b) - set(a) == {"job_id"} and set(a) - set(b) == set()
    assert a["contact_map"] == b["contact_map"] and a["hand_model"] == b["hand_model"]
    assert len(b["mano"]["hand_pose"]) == 45 and f"job {b['job_id']} on {s.base}" in r.stdout
    hand = trimesh.load(tmp_path / "h.obj", process=False)
    np.testing.assert_allclose(np.asarray(hand.vertices), np.asarray(b["vertices"]), atol=1e-3)
    # contact-maps, both ways.
    for extra in ([], ["--server", s.base]):
        out = tmp_path / f"maps{len(extra)}.json"
        r = run_cli(
            "contact-maps", str(src), "--units", "mm", "--n-samples", "2", "--seed", "4", "--out", str(out), *extra
        )
        assert r.returncode == 0, r.stderr
    m0, m2 = json.loads((tmp_path / "maps0.json").read_text()), json.loads((tmp_path / "maps2.json").read_text())
    assert m0["labels"] == m2["labels"] and m0["fingers"][1] == "thumb" and len(m0["labels"]) == 2
    # A server's refusal is a one-line error too.
    r = run_cli("grasp", str(src), "--server", s.base, "--iterations", "0", "--out", str(tmp_path / "x.json"))
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1 and "iterations" in r.stderr
    r = run_cli("grasp", str(src), "--server", "http://127.0.0.1:9", "--out", str(tmp_path / "x.json"))
    assert r.returncode == 2 and "could not talk to the server" in r.stderr


def test_server_mode_over_grpc_writes_the_same_file(tmp_path, start_service):
    """--server grpc://host:port: the same file as over HTTP, and the hand OBJ made from the result."""
    s = start_service()
    src = tmp_path / "box.stl"
    trimesh.creation.box((60.0, 45.0, 110.0)).export(src)
    common = [str(src), *FAST, "--units", "mm", "--seed", "4"]
    files = {}
    for name, server in (("http", s.base), ("grpc", f"grpc://{s.grpc_target}")):
        files[name] = tmp_path / f"{name}.json"
        r = run_cli(
            "grasp", *common, "--server", server, "--out", str(files[name]), "--hand-obj", str(tmp_path / f"{name}.obj")
        )
        assert r.returncode == 0, r.stderr
    a, b = json.loads(files["http"].read_text()), json.loads(files["grpc"].read_text())
    assert set(a) == set(b) and "faces" not in b
    assert a["contact_map"] == b["contact_map"] and a["mano"] == b["mano"] and a["candidates"] == b["candidates"]
    np.testing.assert_allclose(
        trimesh.load(tmp_path / "grpc.obj", process=False).vertices,
        trimesh.load(tmp_path / "http.obj", process=False).vertices,
        atol=1e-5,
    )
    r = run_cli(
        "contact-maps",
        str(src),
        "--units",
        "mm",
        "--seed",
        "4",
        "--out",
        str(tmp_path / "m.json"),
        "--server",
        f"grpc://{s.grpc_target}",
    )
    assert r.returncode == 0, r.stderr
    assert json.loads((tmp_path / "m.json").read_text())["fingers"][1] == "thumb"
    r = run_cli(
        "grasp",
        str(src),
        "--units",
        "mm",
        "--server",
        f"grpc://{s.grpc_target}",
        "--iterations",
        "0",
        "--out",
        str(tmp_path / "x.json"),
    )
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1 and "iterations" in r.stderr


def test_a_depth_image_a_camera_and_a_table_from_the_command_line(tmp_path):
    from PIL import Image

    from tests.model.io.test_depth import K, render

    lo, hi = np.array([-0.035, 0.02, 0.66]), np.array([0.035, 0.1, 0.74])
    png = tmp_path / "scene.png"
    Image.fromarray(np.round(render(lo, hi) * 1000).astype(np.uint16)).save(png)
    out = tmp_path / "d.json"
    intr = f"{K.fx},{K.fy},{K.cx},{K.cy}"
    r = run_cli("grasp", str(png), "--intrinsics", intr, *FAST, "--out", str(out))
    assert r.returncode == 0, r.stderr
    res = json.loads(out.read_text())
    assert res["plane_clearance"] >= -0.002 - 1e-6 and any("table plane was fitted" in n for n in res["notes"])
    # The hand is at the box, in the camera frame: after 15 iterations, some of it within 5 cm.
    v = np.asarray(res["vertices"])
    assert np.linalg.norm(np.maximum(lo - v, 0) + np.maximum(v - hi, 0), axis=1).min() < 0.05
    maps = tmp_path / "m.json"
    r = run_cli("contact-maps", str(png), "--intrinsics", intr, "--out", str(maps))
    assert r.returncode == 0, r.stderr
    assert len(json.loads(maps.read_text())["labels"][0]) > 500
    # A cloud with its table and camera given by hand; a bad plane and bad intrinsics are named.
    cloud = tmp_path / "c.npy"
    pts = np.asarray(trimesh.sample.sample_surface(trimesh.creation.box((0.06, 0.05, 0.08)), 800, seed=0)[0])
    np.save(cloud, pts[pts[:, 1] < 0] + [0, 0, 0.04])
    r = run_cli(
        "grasp", str(cloud), *FAST, "--camera", "0,-0.4,0.2", "--support-plane", "0,0,1,0,0,0", "--out", str(out)
    )
    assert r.returncode == 0, r.stderr
    assert json.loads(out.read_text())["plane_clearance"] >= -0.002 - 1e-6
    for flags, field in (
        (["--support-plane", "0,0,0,0,0,0"], "support_plane.normal"),
        (["--intrinsics", "1,2"], "intrinsics"),
    ):
        r = run_cli("grasp", str(cloud if flags[0] != "--intrinsics" else png), *FAST, *flags, "--out", str(out))
        assert r.returncode != 0 and field in r.stderr, r.stderr


def test_left_hand_regions_and_k_grasps(tmp_path):
    mesh = trimesh.creation.cylinder(radius=30.0, height=120.0)  # millimetres
    src = tmp_path / "can.stl"
    mesh.export(src)
    out, obj = tmp_path / "r.json", tmp_path / "hand.obj"
    args = ["grasp", str(src), *FAST, "--units", "mm", "--hand", "left", "--n-grasps", "2"]
    args += ["--contact-region", "box:-100,-100,0,100,100,100", "--avoid-region", "sphere:0,0,-60,25"]
    r = run_cli(*args, "--out", str(out), "--hand-obj", str(obj))
    assert r.returncode == 0, r.stderr
    res = json.loads(out.read_text())
    assert res["hand_model"]["side"] == "left" and res["hand_model"]["hash"] == load_hand_asset(side="left").hash
    assert len(res["candidates"]) == 4  # two maps (one per grasp asked for), two directions each
    assert 1 <= len(res["grasps"]) <= 2 and res["avoid_clearance"] is not None
    for k in range(len(res["grasps"])):
        hand = trimesh.load(obj if k == 0 else tmp_path / f"hand-{k}.obj", process=False)
        np.testing.assert_allclose(hand.vertices, res["grasps"][k]["vertices"], atol=1e-3)
    for flag, text, words in (
        ("--contact-region", "box:1,2,3", "6 numbers"),
        ("--contact-region", "sphere:500,500,500,1", "contact_region holds 0"),
        ("--avoid-region", "cube:1", "avoid_region must be"),
    ):
        r = run_cli("grasp", str(src), *FAST, "--units", "mm", flag, text, "--out", str(out))
        assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1 and words in r.stderr, r.stderr
