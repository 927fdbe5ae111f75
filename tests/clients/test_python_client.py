"""The Python SDK against a real server: sync and async, every input kind, typed errors, retries
on 429, cancellation, progress, timeouts, and an install that needs no torch."""

from __future__ import annotations

import ast
import asyncio
import subprocess
import sys
import threading
import time
import tomllib
from pathlib import Path

import httpx
import numpy as np
import pytest
import trimesh
from graingrasp_client import (
    AsyncGraspClient,
    GraspClient,
    GraspTimeout,
    InvalidInput,
    JobCancelled,
    NotFound,
    QueueFull,
    RetryPolicy,
    Unauthorized,
)
from graingrasp_client.inputs import GraspOptions

from tests.harness import REPO, ServiceProcess

SMALL = {"iterations": 30, "directions": 2}
LONG = {"iterations": 2000, "directions": 6}
CLIENT = REPO / "clients" / "python"


@pytest.fixture(scope="module")
def svc(tmp_path_factory):
    with ServiceProcess(tmp_path_factory.mktemp("sdk"), grpc=False) as s:
        yield s


class Counting(httpx.HTTPTransport):
    """A real transport that counts what it sends (to see the retries)."""

    def __init__(self):
        super().__init__()
        self.sent: list[tuple[str, str, int]] = []

    def handle_request(self, request):
        r = super().handle_request(request)
        self.sent.append((request.method, request.url.path, r.status_code))
        return r


def test_grasp_from_an_array_returns_numpy_mano(svc, box_cloud, tmp_path):
    with GraspClient(svc.base) as gc:
        res = gc.grasp(box_cloud, seed=2, **SMALL)
        assert res.hand_pose.shape == (45,) and res.global_orient.shape == (3,) and res.betas.shape == (10,)
        assert res.transl.shape == (3,) and res.hand_pose.dtype == np.float64
        assert res.hand_model["name"] == "builtin" and res.contact_map.shape == (500,)
        assert res.vertices.shape[1] == 3 and res.faces.shape[1] == 3
        assert [c.rank for c in res.candidates] == [0, 1] and res.candidates[0].mano["hand_pose"].shape == (45,)
        # save_obj writes the same hand the service exports.
        obj = trimesh.load(res.save_obj(tmp_path / "hand.obj"), process=False)
        served = trimesh.load(trimesh.util.wrap_as_stream(gc.hand_mesh(res.job_id)), file_type="obj", process=False)
        np.testing.assert_allclose(obj.vertices, res.vertices, atol=1e-5)
        np.testing.assert_allclose(np.sort(served.vertices, 0), np.sort(obj.vertices, 0), atol=1e-5)
        back = res.save_json(tmp_path / "r.json").read_text()
        assert res.job_id in back and '"hand_pose"' in back


def test_mesh_file_trimesh_and_npy_inputs(svc, box_stl, box_cloud, tmp_path):
    (tmp_path / "box.stl").write_bytes(box_stl)
    np.save(tmp_path / "cloud.npy", box_cloud)
    with GraspClient(svc.base) as gc:
        r1 = gc.grasp(tmp_path / "box.stl", units="mm", **SMALL)
        assert r1.units == "mm" and 100 < np.ptp(r1.vertices, axis=0).max() < 250
        r2 = gc.grasp(trimesh.creation.box((0.06, 0.05, 0.08)), **SMALL)
        assert r2.units == "m" and 0.1 < np.ptp(r2.vertices, axis=0).max() < 0.25
        maps = gc.contact_maps(tmp_path / "cloud.npy", n_samples=2, seed=5)
        same = gc.contact_maps(box_cloud, n_samples=2, seed=5)
        assert maps.labels.shape == (2, 500) and maps.fingers[1] == "thumb"
        assert (maps.labels == same.labels).mean() > 0.99  # the array went as float32


def test_options_reach_the_service(svc, box_cloud):
    with GraspClient(svc.base) as gc:
        res = gc.grasp(box_cloud, finger_weights=[1, 1, 1, 1, 0], n_samples=2, joints=True, **SMALL)
        assert res.finger_weights["pinky"] == 0.0 and {c.sample for c in res.candidates} == {0, 1}
        assert res.joints.shape == (21, 3)


def test_progress_callback_and_cancel(svc, box_cloud):
    seen = []
    with GraspClient(svc.base) as gc:
        gc.grasp(box_cloud, iterations=200, directions=2, progress=lambda f, job: seen.append(f))
        assert seen and seen == sorted(seen) and seen[-1] == 1.0
        job = gc.submit(box_cloud, **LONG)
        time.sleep(1.0)
        gc.cancel(job.id)
        with pytest.raises(JobCancelled):
            gc.result(job.id, timeout=60)


def test_typed_errors_carry_the_problem(svc, box_cloud):
    with GraspClient(svc.base) as gc:
        with pytest.raises(InvalidInput) as e:
            gc.grasp(box_cloud[:10])
        assert e.value.status == 422 and e.value.field == "points" and "64" in e.value.detail
        with pytest.raises(InvalidInput) as e:
            gc.grasp(box_cloud, finger_weights={"thumb": 0, "index": 0, "middle": 0, "ring": 0, "pinky": 0})
        assert e.value.field == "finger_weights"
        with pytest.raises(NotFound) as e:
            gc.job("0123456789abcdef")
        assert e.value.type == "/problems/job-not-found"
        job = gc.submit(box_cloud, **LONG)
        with pytest.raises(GraspTimeout) as e:
            gc.result(job.id, timeout=1.0)
        assert e.value.job_id == job.id and gc.job(job.id).state in ("queued", "running")  # still there
        gc.cancel(job.id)
        with pytest.raises(ValueError, match=r"\(N, 3\)"):
            gc.grasp(np.zeros((10, 2)))


def test_retries_on_429_then_gives_up_or_gets_through(start_service, box_cloud):
    s = start_service(grpc=False, queue_depth=1)
    quick = RetryPolicy(attempts=3, backoff_s=0.05, max_backoff_s=0.2)
    with GraspClient(s.base, retry=quick) as gc:
        running = gc.submit(box_cloud, **LONG)
        while gc.job(running.id).state != "running":
            time.sleep(0.05)
        queued = gc.submit(box_cloud, **LONG)
        t = Counting()
        with GraspClient(s.base, retry=quick, transport=t) as full:
            with pytest.raises(QueueFull) as e:
                full.submit(box_cloud, **SMALL)
        assert [x[2] for x in t.sent] == [429, 429, 429] and e.value.retry_after >= 1
        # Room appears while the client backs off: it gets through without the caller seeing a 429.
        threading.Timer(0.5, lambda: gc.cancel(queued.id)).start()
        t = Counting()
        patient = RetryPolicy(attempts=10, backoff_s=0.2, max_backoff_s=0.4)
        with GraspClient(s.base, retry=patient, transport=t) as full:
            job = full.submit(box_cloud, **SMALL)
        assert job.state == "queued" and t.sent[0][2] == 429 and t.sent[-1][2] == 202
        gc.cancel(running.id)


def test_async_client(svc, box_cloud):
    async def go():
        async with AsyncGraspClient(svc.base) as gc:
            results = await asyncio.gather(*(gc.grasp(box_cloud, seed=i, **SMALL) for i in range(2)))
            maps = await gc.contact_maps(box_cloud, n_samples=3)
            with pytest.raises(InvalidInput):
                await gc.submit(box_cloud, iterations=0)
            job = await gc.submit(box_cloud, **LONG)
            await gc.cancel(job.id)
            with pytest.raises(JobCancelled):
                await gc.result(job.id, timeout=60)
            return results, maps

    results, maps = asyncio.run(go())
    assert [r.hand_pose.shape for r in results] == [(45,), (45,)] and results[0].job_id != results[1].job_id
    assert maps.labels.shape == (3, 500)


def test_api_key(start_service, box_cloud):
    s = start_service(grpc=False, env={"GRAINGRASP_API_KEYS": "sdk-key"})
    with GraspClient(s.base) as gc, pytest.raises(Unauthorized):
        gc.contact_maps(box_cloud)
    with GraspClient(s.base, api_key="sdk-key") as gc:
        assert gc.contact_maps(box_cloud).labels.shape == (1, 500)


def test_the_client_package_needs_no_torch_and_no_server_code():
    project = tomllib.loads((CLIENT / "pyproject.toml").read_text())["project"]
    assert sorted(d.split(">")[0] for d in project["dependencies"]) == ["httpx", "numpy"]
    # transport="grpc" is an extra: grpcio and protobuf, still no torch.
    assert sorted(d.split(">")[0] for d in project["optional-dependencies"]["grpc"]) == ["grpcio", "protobuf"]
    for f in (CLIENT / "graingrasp_client").glob("*.py"):
        for node in ast.walk(ast.parse(f.read_text())):
            names = (
                [a.name for a in node.names]
                if isinstance(node, ast.Import)
                else ([node.module or ""] if isinstance(node, ast.ImportFrom) and not node.level else [])
            )
            assert not [n for n in names if n.split(".")[0] in ("torch", "model", "service")], f
    code = "import sys, graingrasp_client; print(sorted(m for m in ('torch', 'model', 'service') if m in sys.modules))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=Path("/"), check=True)
    assert out.stdout.strip() == "[]"


def test_regions_hand_and_n_grasps(svc, box_cloud):
    with GraspClient(svc.base) as gc:
        res = gc.grasp(
            box_cloud,
            iterations=30,
            directions=2,
            hand="left",
            contact_region={"min": [-1, -1, 0.0], "max": [1, 1, 1]},
            avoid_region=box_cloud[:, 2] < -0.03,
            n_grasps=2,
        )
        assert res.side == "left" and 1 <= len(res.grasps) <= 2 and res.grasps[0].index == 0
        np.testing.assert_allclose(res.grasps[0].vertices, res.vertices)
        assert res.avoid_clearance >= 0.005 and np.all(res.contact_map[box_cloud[:, 2] < 0] == 0)
        assert res.to_obj(0).count("\nf ") == len(res.faces)
        mesh = gc.hand_mesh(res.job_id, "obj", grasp=0)
        assert mesh.count(b"\nv ") == len(res.vertices)
        maps = gc.contact_maps(box_cloud, contact_region={"center": [0, 0, 0.04], "radius": 0.05}, hand="left")
        far = np.linalg.norm(box_cloud - [0, 0, 0.04], axis=1) > 0.05
        assert maps.hand_model["side"] == "left" and np.all(maps.labels[:, far] == 0)
    with pytest.raises(ValueError):
        GraspOptions(contact_region=[0.1, 0.2]).body()  # numbers are neither a mask nor a shape
