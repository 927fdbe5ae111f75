"""The HTTP service as a real uvicorn process on a free port."""

import hashlib
import json
import subprocess
import urllib.request

import pytest

from model.hand.asset import load_hand_asset
from model.weights import shipped_weights
from tests.harness import REPO, graingrasp_cmd

NO_STATE = ["serve", "--grpc-port", "0", "--job-store", ":memory:"]


def _get(url: str):
    with urllib.request.urlopen(url, timeout=5) as r:
        return r.status, json.loads(r.read())


@pytest.fixture
def server(start_service):
    return start_service(grpc=False).base


def test_health_and_info(server):
    assert _get(server + "/healthz") == (200, {"status": "ok"})
    status, info = _get(server + "/info")
    asset = load_hand_asset("builtin")
    assert status == 200
    assert info["hand_model"] == {"name": "builtin", "hash": asset.hash, "vertices": asset.num_vertices}
    # The shipped weights, loaded once at start-up, named by content hash.
    parts = {w["part"]: w for w in info["weights"]}
    assert set(parts) == {"cvae", "classifier", "completion", "classifier_view"} and info["contact_maps"] == "cvae"
    assert info["e_net"] is True
    for part, w in parts.items():
        digest = hashlib.sha256(shipped_weights(part).read_bytes()).hexdigest()[:16]
        assert w["source"] == "shipped" and w["sha256"] == digest and w["parameters"] > 1000


def test_bad_hand_model_fails_start(port, tmp_path):
    r = subprocess.run(
        graingrasp_cmd() + NO_STATE + ["--port", str(port), "--model", str(tmp_path / "nope.pkl")],
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert r.returncode != 0
    assert "hand model file not found" in (r.stdout + r.stderr)


@pytest.mark.parametrize(
    "content,message", [(None, "CVAE weights not found"), (b"PK\x03\x04 cut", "not a readable weights file")]
)
def test_bad_weights_fail_start(port, tmp_path, content, message):
    path = tmp_path / "cvae.pt"
    if content is not None:
        path.write_bytes(content)
    r = subprocess.run(
        graingrasp_cmd() + NO_STATE + ["--port", str(port), "--cvae", str(path)],
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert r.returncode != 0 and message in (r.stdout + r.stderr)
