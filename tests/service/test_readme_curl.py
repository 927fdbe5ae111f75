"""The README's curl examples, run as they are against a real server (only the port changes)."""

from __future__ import annotations

import json
import re
import subprocess

import numpy as np
import trimesh

from tests.harness import REPO

README = (REPO / "README.md").read_text()


def _curl_block() -> str:
    blocks = re.findall(r"```sh\n(.*?)```", README, re.S)
    (block,) = [b for b in blocks if "curl -s" in b and "/grasp" in b]
    return block


def _commands(block: str) -> list[str]:
    """Shell commands of the block: continuation lines joined, comments dropped."""
    joined = block.replace("\\\n", " ")
    out = []
    for line in joined.splitlines():
        line = re.sub(r"\s+#[^'\"]*$", "", line).strip()
        if line and not line.startswith("#"):
            out.append(line)
    return out


def test_every_route_has_a_curl_example():
    from service.app import create_app

    block = _curl_block()
    paths = {r.path for r in create_app().routes if hasattr(r, "methods")} - {
        "/openapi.json",
        "/docs",
        "/docs/oauth2-redirect",
        "/redoc",
    }
    routes = {p.replace("{job_id}", "$ID").replace(".{fmt}", ".obj") for p in paths}
    missing = [p for p in routes if not p.startswith("/viewer") and p != "/" and p not in block]
    assert not missing, f"README has no curl example for {missing}"


def test_curl_examples_run(tmp_path, start_service):
    s = start_service(grpc=False)
    trimesh.creation.cylinder(radius=35.0, height=90.0, sections=48).export(tmp_path / "mug.obj")
    pts, _ = trimesh.sample.sample_surface(trimesh.creation.box((0.06, 0.05, 0.08)), 400, seed=0)
    (tmp_path / "request.json").write_text(json.dumps({"points": np.asarray(pts).tolist(), "iterations": 30}))
    script = "set -euo pipefail\n" + "\n".join(
        # Each command's output on its own line, so that each can be checked.
        f"{c.replace('localhost:8000', f'127.0.0.1:{s.port}')}; echo; echo '=== {i}'"
        for i, c in enumerate(_commands(_curl_block()))
    )
    r = subprocess.run(["bash", "-c", script], cwd=tmp_path, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    outs = re.split(r"\n=== \d+\n?", r.stdout)
    assert json.loads(outs[0]) == {"status": "ok"} and json.loads(outs[1])["status"] == "ready"
    assert json.loads(outs[2])["hand_model"]["name"] == "builtin"
    assert np.array(json.loads(outs[3])["labels"]).shape == (4, 3000)
    graspd = json.loads(outs[4])
    assert graspd["state"] == "succeeded" and graspd["result"]["finger_weights"]["pinky"] == 0.0
    assert len(graspd["result"]["vertices"]) > 700
    job = json.loads(outs[6])
    assert job["state"] == "succeeded" and len(job["result"]["mano"]["hand_pose"]) == 45
    assert trimesh.load(tmp_path / "hand.obj", process=False).vertices.shape[1] == 3
    assert json.loads(outs[8])["state"] == "succeeded"  # DELETE of a finished job leaves it
    assert 'graingrasp_jobs{state="succeeded"}' in outs[9]
