"""The HTTP API end to end against a real `graingrasp serve` (uvicorn, one worker, free ports)."""

from __future__ import annotations

import base64
import io
import json
import time

import numpy as np
import pytest
import torch
import trimesh

from model.hand.asset import load_hand_asset
from model.hand.layer import HandLayer
from tests.harness import ServiceProcess, http_json

SMALL = {"iterations": 30, "directions": 2}


@pytest.fixture(scope="module")
def svc(tmp_path_factory):
    with ServiceProcess(tmp_path_factory.mktemp("api"), grpc=False) as s:
        yield s


@pytest.fixture(scope="module")
def hand():
    return load_hand_asset("builtin")


def multipart(fields: dict[str, str], files: dict[str, tuple[str, bytes]]) -> tuple[bytes, dict]:
    """A multipart/form-data body built by hand, as curl -F sends it."""
    boundary = "graingrasp-test-boundary"
    out = io.BytesIO()
    for k, v in fields.items():
        out.write(f'--{boundary}\r\nContent-Disposition: form-data; name="{k}"\r\n\r\n{v}\r\n'.encode())
    for k, (name, data) in files.items():
        out.write(
            f'--{boundary}\r\nContent-Disposition: form-data; name="{k}"; filename="{name}"\r\n'
            "Content-Type: application/octet-stream\r\n\r\n".encode()
        )
        out.write(data + b"\r\n")
    out.write(f"--{boundary}--\r\n".encode())
    return out.getvalue(), {"Content-Type": f"multipart/form-data; boundary={boundary}"}


def npy_bytes(a: np.ndarray) -> bytes:
    buf = io.BytesIO()
    np.save(buf, a)
    return buf.getvalue()


def test_contact_maps_json_b64_and_upload_agree(svc, box_cloud, hand):
    st, _, a = http_json("POST", svc.url("/contact_maps"), {"points": box_cloud.tolist(), "n_samples": 3, "seed": 7})
    assert st == 200
    labels = np.array(a["labels"])
    assert labels.shape == (3, 500) and labels.min() >= 0 and labels.max() <= 5
    assert a["fingers"] == ["none", "thumb", "index", "middle", "ring", "pinky"]
    assert (
        a["source"] == "cvae"
        and a["seed"] == 7
        and a["hand_model"] == {"name": "builtin", "hash": hand.hash, "side": "right"}
    )
    # Samples of z differ, and fingers do touch the object.
    assert (labels > 0).sum() > 0 and not np.array_equal(labels[0], labels[1])
    st, _, again = http_json(
        "POST", svc.url("/contact_maps"), {"points": box_cloud.tolist(), "n_samples": 3, "seed": 7}
    )
    assert again["labels"] == a["labels"]  # a seed reproduces its maps
    b64 = base64.b64encode(box_cloud.astype("<f4").tobytes()).decode()
    st, _, b = http_json("POST", svc.url("/contact_maps"), {"points_b64": b64, "n_samples": 3, "seed": 7})
    assert st == 200 and (np.array(b["labels"]) == labels).mean() > 0.99  # float32 rounding only
    body, headers = multipart({"n_samples": "3", "seed": "7"}, {"file": ("cloud.npy", npy_bytes(box_cloud))})
    st, _, c = http_json("POST", svc.url("/contact_maps"), body, headers)
    assert st == 200 and c["labels"] == a["labels"]


def test_grasp_wait_returns_a_hand_that_its_mano_parameters_reproduce(svc, box_cloud, hand):
    req = {
        "points": box_cloud.tolist(),
        **SMALL,
        "seed": 3,
        "return": {"vertices": True, "faces": True, "joints": True},
    }
    st, headers, job = http_json("POST", svc.url("/grasp?wait=120"), req)
    assert st == 200, job
    assert job["state"] == "succeeded" and headers["Location"] == f"/jobs/{job['id']}" and job["attempts"] == 1
    r = job["result"]
    assert r["hand_model"] == {"name": "builtin", "hash": hand.hash, "side": "right"} and r["units"] == "m"
    m = r["mano"]
    assert [len(m[k]) for k in ("global_orient", "hand_pose", "betas", "transl")] == [3, 45, 10, 3]
    # Ranked: the shipped classifier's hold head puts the hand most likely to hold first (both
    # directions ran to the end: nothing to prune among 2).
    ranks = [c["rank"] for c in r["candidates"]]
    assert ranks == list(range(len(ranks))) and len(ranks) == 2 and r["candidates"][0]["mano"] == m
    holds = [c["hold_probability"] for c in r["candidates"]]
    assert all(0.0 < h < 1.0 for h in holds) and holds == sorted(holds, reverse=True)
    p = r["candidates"][0]["classifier_probability"]
    assert 0.0 < p < 1.0 and p != holds[0]
    verts = np.array(r["vertices"])
    assert verts.shape == (hand.num_vertices, 3) and np.array(r["faces"]).shape == hand.faces.shape
    assert np.array(r["joints"]).shape == (21, 3)
    layer = HandLayer(hand, dtype=torch.float64)
    out = layer(**{k: torch.tensor([m[k]], dtype=torch.float64) for k in m}, return_normals=False)
    np.testing.assert_allclose(out.vertices[0].numpy(), verts, atol=1e-6)
    assert r["contact_map"]["source"] == "geometric" and len(r["contact_map"]["labels"]) == 500  # a whole cloud
    assert set(r["timings"]) >= {"total_s", "optimize_s", "queued_s"}

    # The hand mesh in three formats, each the same vertices.
    for fmt in ("obj", "ply", "glb"):
        st, hdr, data = http_json("GET", svc.url(f"/jobs/{job['id']}/hand.{fmt}"))
        assert st == 200 and isinstance(data, bytes | dict)
        raw = data if isinstance(data, bytes) else None
        mesh = trimesh.load(io.BytesIO(raw), file_type=fmt, force="mesh", process=False)
        assert len(mesh.faces) == len(hand.faces)
        np.testing.assert_allclose(np.sort(mesh.vertices[:, 0]), np.sort(verts[:, 0]), atol=1e-5)


def test_grasp_poll_reports_progress_and_trims_the_result(svc, box_cloud):
    st, headers, job = http_json(
        "POST", svc.url("/grasp"), {"points": box_cloud.tolist(), "iterations": 150, "directions": 2}
    )
    assert st == 202 and job["state"] in ("queued", "running") and job["result"] is None
    fractions = []
    deadline = time.time() + 120
    while time.time() < deadline:
        st, _, job = http_json("GET", svc.url(headers["Location"]))
        if job["progress"]:
            fractions.append(job["progress"]["fraction"])
        if job["state"] == "succeeded":
            break
        time.sleep(0.1)
    assert job["state"] == "succeeded"
    assert fractions and fractions == sorted(fractions) and 0 < fractions[0] <= 1
    r = job["result"]
    # Not asked for: no vertices, faces, joints or trajectory in the answer.
    assert r["vertices"] is None and r["faces"] is None and r["joints"] is None and r["trajectory"] is None


def test_mesh_upload_in_millimetres(svc, box_stl):
    body, headers = multipart(
        {"units": "mm", "iterations": "30", "directions": "2", "return": '{"vertices": true}'},
        {"file": ("box.stl", box_stl)},
    )
    st, _, job = http_json("POST", svc.url("/grasp?wait=120"), body, headers)
    assert st == 200 and job["state"] == "succeeded", job
    r = job["result"]
    verts = np.array(r["vertices"])
    assert r["units"] == "mm" and r["mano_units"] == "m"
    # The hand is about 18 cm long: in millimetres its extent is over 100.
    assert 100 < np.ptp(verts, axis=0).max() < 250
    # MANO translation stays metric whatever the input units.
    assert np.abs(r["mano"]["transl"]).max() < 1.0


def test_given_contact_map_is_used_as_it_is(svc, box_cloud):
    st, _, maps = http_json("POST", svc.url("/contact_maps"), {"points": box_cloud.tolist(), "seed": 1})
    labels = maps["labels"][0]
    present = {f: float(any(x == c for x in labels)) for c, f in enumerate(maps["fingers"]) if c}
    req = {"points": box_cloud.tolist(), "contact_map": labels, "finger_weights": present, **SMALL}
    st, _, job = http_json("POST", svc.url("/grasp?wait=120"), req)
    assert st == 200 and job["state"] == "succeeded", job
    r = job["result"]
    assert r["contact_map"] == {"labels": labels, "source": "given", "sample": 0}
    assert r["finger_weights"] == present


def test_samples_and_finger_weights(svc, box_cloud):
    req = {"points": box_cloud.tolist(), "n_samples": 2, "finger_weights": {"pinky": 0}, **SMALL}
    st, _, job = http_json("POST", svc.url("/grasp?wait=120"), req)
    assert st == 200 and job["state"] == "succeeded", job
    r = job["result"]
    assert sorted({c["sample"] for c in r["candidates"]}) == [0, 1] and len(r["candidates"]) == 4
    assert len(r["contact_maps"]) == 2 and r["contact_map"]["sample"] == r["chosen"]["sample"]
    assert r["finger_weights"]["pinky"] == 0.0
    assert r["contact_map"]["labels"] == r["contact_maps"][r["chosen"]["sample"]]


def test_objects_outside_a_hands_range_are_named_by_size(svc, box_cloud):
    c = box_cloud - box_cloud.mean(0)
    bead = (c * (0.008 / np.ptp(c, axis=0).max())).tolist()
    st, _, job = http_json("POST", svc.url("/grasp?wait=120"), {"points": bead, **SMALL})
    assert st == 200 and job["state"] == "succeeded", job
    notes = job["result"]["notes"]
    assert any(n.startswith("the object is 0.8 cm across: smaller than a fingertip pinch") for n in notes)
    st, _, maps = http_json("POST", svc.url("/contact_maps"), {"points": bead})
    assert st == 200 and any(n.startswith("the object is 0.8 cm across") for n in maps["notes"])
    speck = (c * (0.003 / np.ptp(c, axis=0).max())).tolist()
    st, _, p = http_json("POST", svc.url("/grasp"), {"points": speck, **SMALL})
    assert st == 422 and p["field"] == "points" and p["detail"].startswith("the object is 3 mm across")


def test_metrics_and_info(svc):
    st, _, info = http_json("GET", svc.url("/info"))
    assert st == 200 and info["workers"] == 1 and info["threads_per_worker"] == 1 and info["api_keys"] is False
    assert info["limits"]["max_points"] == 50_000 and info["limits"]["queue_depth"] == 32
    st, _, text = http_json("GET", svc.url("/metrics"))
    text = text.decode() if isinstance(text, bytes) else str(text)
    assert 'graingrasp_http_requests_total{method="POST",route="/grasp",status="200"}' in text
    assert "graingrasp_workers_alive 1.0" in text and "graingrasp_worker_restarts 0.0" in text
    assert 'graingrasp_jobs{state="succeeded"}' in text


def test_docs_and_openapi(svc):
    st, _, schema = http_json("GET", svc.url("/openapi.json"))
    assert st == 200
    body = schema["paths"]["/grasp"]["post"]["requestBody"]["content"]
    assert set(body) == {"application/json", "multipart/form-data"}
    assert "points_b64" in schema["components"]["schemas"]["GraspRequest"]["properties"]
    st, _, html = http_json("GET", svc.url("/docs"))
    assert st == 200 and b"swagger" in html.lower()


def test_api_keys(start_service, box_cloud):
    s = start_service(grpc=False, env={"GRAINGRASP_API_KEYS": "alpha-key-1, beta-key-2"})
    body = {"points": box_cloud.tolist()}
    st, h, p = http_json("POST", s.url("/contact_maps"), body)
    assert st == 401 and p["type"] == "/problems/unauthorized" and "X-API-Key" in h["WWW-Authenticate"]
    st, _, p = http_json("POST", s.url("/contact_maps"), body, {"X-API-Key": "alpha-key-X"})
    assert st == 401 and p["detail"] == "the API key is wrong"
    st, _, _ = http_json("POST", s.url("/contact_maps"), body, {"X-API-Key": "beta-key-2"})
    assert st == 200
    # A job belongs to the key that submitted it: another key does not see it.
    st, _, j = http_json(
        "POST", s.url("/grasp?wait=60"), {**body, "iterations": 10, "directions": 1}, {"X-API-Key": "beta-key-2"}
    )
    assert st == 200 and j["state"] == "succeeded"
    assert http_json("GET", s.url(f"/jobs/{j['id']}"), headers={"X-API-Key": "beta-key-2"})[0] == 200
    assert http_json("GET", s.url(f"/jobs/{j['id']}"), headers={"X-API-Key": "alpha-key-1"})[0] == 404
    assert http_json("DELETE", s.url(f"/jobs/{j['id']}"), headers={"X-API-Key": "alpha-key-1"})[0] == 404
    assert http_json("GET", s.url(f"/jobs/{j['id']}/hand.obj"), headers={"X-API-Key": "alpha-key-1"})[0] == 404
    st, _, _ = http_json("GET", s.url("/jobs/0123456789abcdef"))
    assert st == 401
    assert http_json("GET", s.url("/healthz"))[0] == 200 and http_json("GET", s.url("/info"))[2]["api_keys"] is True


def test_a_table_and_a_camera_in_millimetres(svc, box_cloud):
    """The box stands on z = -40 mm and was seen from above one side: every hand vertex stays
    above the table, and the map keeps one label per point sent."""
    seen = box_cloud[box_cloud[:, 1] < 0.0] * 1000.0  # the half a camera at -y sees
    req = {
        "points": seen.tolist(),
        "units": "mm",
        **SMALL,
        "camera": [0.0, -300.0, 100.0],
        "support_plane": {"normal": [0, 0, 1], "point": [0, 0, -40.0]},
        "return": {"vertices": True},
    }
    st, _, job = http_json("POST", svc.url("/grasp?wait=120"), req)
    assert st == 200 and job["state"] == "succeeded", job
    r = job["result"]
    lowest = np.array(r["vertices"])[:, 2].min() + 40.0
    assert r["plane_clearance"] == pytest.approx(lowest, abs=1e-3) and lowest >= -2.0 - 1e-3  # mm
    assert all(c["plane_clearance"] >= -2.0 - 1e-3 for c in r["candidates"])
    assert len(r["contact_map"]["labels"]) == len(seen) and "scene" in r["candidates"][0]["energies"]
    assert any("unseen back" in n for n in r["notes"])
    st, _, maps = http_json(
        "POST", svc.url("/contact_maps"), {"points": seen.tolist(), "units": "mm", "camera": [0, -300, 100]}
    )
    assert st == 200 and len(maps["labels"][0]) == len(seen)


def _png16(depth_m: np.ndarray) -> bytes:
    from PIL import Image

    buf = io.BytesIO()
    Image.fromarray(np.round(depth_m * 1000).astype(np.uint16)).save(buf, format="PNG")
    return buf.getvalue()


def test_a_depth_image_of_a_box_on_a_table(svc):
    """A 16-bit PNG in millimetres and the camera's intrinsics: the grasp is on the box, in the
    camera's frame, above the fitted table."""
    from tests.model.io.test_depth import K, render

    lo, hi = np.array([-0.035, 0.02, 0.66]), np.array([0.035, 0.1, 0.74])  # on the table y = 0.1 (down is +y)
    depth = render(lo, hi)
    intr = json.dumps({"fx": K.fx, "fy": K.fy, "cx": K.cx, "cy": K.cy})
    body, headers = multipart(
        {"intrinsics": intr, "iterations": "30", "directions": "2", "return": '{"vertices": true}'},
        {"depth": ("scene.png", _png16(depth))},
    )
    st, _, job = http_json("POST", svc.url("/grasp?wait=120"), body, headers)
    assert st == 200 and job["state"] == "succeeded", job
    r = job["result"]
    verts = np.array(r["vertices"])
    # The hand is at the box, in the camera frame: some of it within 1 cm of the box.
    gap = np.linalg.norm(np.maximum(lo - verts, 0) + np.maximum(verts - hi, 0), axis=1).min()
    assert gap < 0.01 and r["units"] == "m"
    assert r["plane_clearance"] >= -0.002 - 1e-6 and (verts[:, 1] <= 0.1 + 0.002 + 1e-6).all()  # above the table
    assert any("table plane was fitted" in n for n in r["notes"]) and any(
        "nearest the image centre" in n for n in r["notes"]
    )
    body, headers = multipart({"intrinsics": intr}, {"depth": ("scene.png", _png16(depth))})
    st, _, maps = http_json("POST", svc.url("/contact_maps"), body, headers)
    assert st == 200 and len(maps["labels"][0]) > 500 and any("table plane" in n for n in maps["notes"])


def test_bad_depth_uploads_name_the_field(svc):
    from PIL import Image

    from tests.model.io.test_depth import K, render

    good = _png16(render([-0.03, 0.03, 0.7], [0.03, 0.1, 0.76]))
    intr = {"fx": K.fx, "fy": K.fy, "cx": K.cx, "cy": K.cy}
    eight = io.BytesIO()
    Image.fromarray(np.full((40, 40), 9, dtype=np.uint8)).save(eight, format="PNG")
    cases = [
        ({}, {"depth": ("d.png", good)}, "intrinsics"),
        ({"intrinsics": json.dumps({"fx": 500, "fy": 500})}, {"depth": ("d.png", good)}, "intrinsics.cx"),
        ({"intrinsics": json.dumps(dict(intr, fx=0))}, {"depth": ("d.png", good)}, "intrinsics.fx"),
        ({"intrinsics": json.dumps(intr)}, {"depth": ("d.png", eight.getvalue())}, "depth"),
        ({"intrinsics": json.dumps(intr)}, {"depth": ("d.npy", npy_bytes(np.zeros((40, 40), np.float32)))}, "depth"),
        (
            {"intrinsics": json.dumps(intr)},
            {"depth": ("d.png", good), "mask": ("m.npy", npy_bytes(np.ones((10, 10), np.uint8)))},
            "mask",
        ),
        ({"intrinsics": json.dumps(intr)}, {"file": ("c.npy", npy_bytes(np.zeros((100, 3))))}, "intrinsics"),
    ]
    for fields, files, field in cases:
        body, headers = multipart(fields, files)
        st, _, p = http_json("POST", svc.url("/grasp"), body, headers)
        assert st == 422 and p["field"] == field, (field, p)
    st, _, p = http_json("POST", svc.url("/grasp"), {"points": [[0, 0, 0]] * 80, "intrinsics": intr})
    assert st == 422 and p["field"] == "intrinsics"


def test_left_hand_regions_and_distinct_grasps(svc, box_cloud):
    """A left hand, fingertips on the box's top half, the bottom 2 cm kept clear, three distinct
    grasps: each downloadable, the left hand's faces wound outwards."""
    req = {
        "points": box_cloud.tolist(),
        **SMALL,
        "hand": "left",
        "contact_region": {"box": {"min": [-1, -1, 0.0], "max": [1, 1, 1]}},
        "avoid_region": {"box": {"min": [-1, -1, -1], "max": [1, 1, -0.02]}},
        "n_grasps": 3,
        "return": {"vertices": True, "faces": True},
    }
    st, _, job = http_json("POST", svc.url("/grasp?wait=180"), req)
    assert st == 200 and job["state"] == "succeeded", job
    r = job["result"]
    assert r["hand_model"]["side"] == "left" and r["hand_model"]["name"] == "builtin"
    labels = np.array(r["contact_map"]["labels"])
    assert np.all(labels[box_cloud[:, 2] < 0.0] == 0) and set(labels[labels > 0]) == {1, 2, 3, 4, 5}
    assert r["avoid_clearance"] >= 0.005 and r["avoid_clearance"] == r["candidates"][0]["avoid_clearance"]
    grasps = r["grasps"]
    assert 1 <= len(grasps) <= 3 and grasps[0]["candidate"] == 0 and grasps[0]["mano"] == r["mano"]
    assert len(grasps) == 1 or set(r["diversity"]) == {"tip_spread", "cluster_entropy", "cluster_size"}
    mesh = trimesh.Trimesh(np.array(r["vertices"]), np.array(r["faces"]), process=False)
    assert mesh.volume > 0  # outward normals: the mirrored hand's faces were re-wound
    for k, g in enumerate(grasps):
        st, h, data = http_json("GET", svc.url(f"/jobs/{job['id']}/hand.obj?grasp={k}"))
        got = trimesh.load(io.BytesIO(data), file_type="obj", process=False)
        np.testing.assert_allclose(got.vertices, g["vertices"], atol=1e-5)
    st, _, p = http_json("GET", svc.url(f"/jobs/{job['id']}/hand.obj?grasp={len(grasps)}"))
    assert st == 422 and p["field"] == "grasp"
    st, _, maps = http_json("POST", svc.url("/contact_maps"), {"points": box_cloud.tolist(), "hand": "left"})
    assert st == 200 and maps["hand_model"]["side"] == "left"


def test_evaluate_a_mesh_upload(svc, box_stl):
    """evaluate: true on a mesh runs the protocol, the hold test and force closure in the worker:
    the figures the evaluation library gives for the same hand and mesh."""
    from model.evaluation import EvaluationConfig, evaluate_grasp

    body, headers = multipart(
        {"units": "mm", "iterations": "60", "directions": "2", "evaluate": "true", "return": '{"vertices": true}'},
        {"file": ("box.stl", box_stl)},
    )
    st, _, job = http_json("POST", svc.url("/grasp?wait=180"), body, headers)
    assert st == 200 and job["state"] == "succeeded", job
    r = job["result"]
    e = r["evaluation"]
    assert r["grasps"][0]["evaluation"] == e and e["protocol"]["hold_test"] is True
    assert set(e["hold_displacements_cm"]) == {"+x", "-x", "+y", "-y", "+z", "-z"}
    box = trimesh.load(io.BytesIO(box_stl), file_type="stl")
    hand = load_hand_asset("builtin")
    m = evaluate_grasp(
        np.array(r["vertices"]) / 1000,
        hand.faces,
        box.vertices / 1000,
        box.faces,
        config=EvaluationConfig(hold_test=True),
    )
    # The drop is chaotic (../shared/notes/evaluation-facts.md): the hand read back from the JSON's
    # millimetres differs by ~1e-12 m, which can move a direction near the 2 cm bound.
    assert e["success"] == m.success and abs(e["hold_directions"] - m.hold_directions) <= 1
    assert e["volume_cm3"] == pytest.approx(m.volume_cm3, abs=1e-6) and e["epsilon"] == pytest.approx(m.epsilon)
