"""The SDK's gRPC transport against a real server (HTTP and gRPC on): the same grasp as over HTTP,
every input kind, typed errors, retries on RESOURCE_EXHAUSTED, progress from the watch stream,
cancellation, API keys, readiness, and the async client."""

from __future__ import annotations

import asyncio
import socket
import threading
import time

import grpc
import numpy as np
import pytest
import trimesh
from graingrasp_client import (
    AsyncGraspClient,
    AsyncHttpGraspClient,
    CallTimeout,
    ClientBase,
    GraspClient,
    GraspClientError,
    GraspTimeout,
    HttpGraspClient,
    InvalidInput,
    JobCancelled,
    NotFound,
    QueueFull,
    RetryPolicy,
    Unauthorized,
    Unavailable,
)
from graingrasp_client import grpc_transport as gt
from graingrasp_client.grpc_client import AsyncGrpcGraspClient, GrpcGraspClient
from graingrasp_client.inputs import GraspOptions, depth_input

from tests.harness import ServiceProcess, http_json

SMALL = {"iterations": 30, "directions": 2}
LONG = {"iterations": 2000, "directions": 6}
QUICK = RetryPolicy(attempts=3, backoff_s=0.05, max_backoff_s=0.2)


@pytest.fixture(scope="module")
def svc(tmp_path_factory):
    with ServiceProcess(tmp_path_factory.mktemp("sdk_grpc")) as s:
        yield s


def grpc_calls(svc, method: str, code: str) -> float:
    text = http_json("GET", svc.url("/metrics"))[2].decode()
    want = f'graingrasp_grpc_requests_total{{code="{code}",method="{method}"}}'
    return next((float(x.split()[-1]) for x in text.splitlines() if x.startswith(want)), 0.0)


def test_transport_picks_the_class_and_refuses_unknown_ones(svc):
    with GraspClient(svc.grpc_target, transport="grpc") as gc:
        assert isinstance(gc, GrpcGraspClient) and gc.target == svc.grpc_target
    with GraspClient(f"grpc://{svc.grpc_target}/", transport="grpc") as gc:
        assert gc.target == svc.grpc_target
    with GraspClient(svc.grpc_target, None, 30.0, None, "grpc") as gc:  # positionally too
        assert isinstance(gc, GrpcGraspClient) and gc.ready()
    assert isinstance(AsyncGraspClient(svc.grpc_target, transport="grpc"), AsyncGrpcGraspClient)
    with pytest.raises(ValueError, match="transport must be"):
        GraspClient(svc.base, transport="carrier pigeon")
    with GraspClient(svc.base) as http:
        assert isinstance(http, HttpGraspClient) and isinstance(http, ClientBase) and http.ready()
    assert isinstance(AsyncGraspClient(svc.base), AsyncHttpGraspClient)

    class Mine(GrpcGraspClient):  # a subclass of one transport's client is an ordinary subclass
        pass

    with Mine(svc.grpc_target) as mine:
        assert mine.ready()


class _Failed(grpc.RpcError):
    """A call's failure as grpc reports it."""

    def __init__(self, code, trailing=()):
        self._code, self._trailing = code, trailing

    def code(self):
        return self._code

    def details(self):
        return "made up"

    def trailing_metadata(self):
        return self._trailing


def test_a_submit_is_retried_only_when_the_server_says_no_job_was_made():
    bare = _Failed(grpc.StatusCode.UNAVAILABLE)  # may have reached the server before it went away
    hinted = _Failed(grpc.StatusCode.UNAVAILABLE, (("retry-after", "5"),))  # the server is not ready
    full = _Failed(grpc.StatusCode.RESOURCE_EXHAUSTED, (("retry-after", "3"),))
    too_big = _Failed(grpc.StatusCode.RESOURCE_EXHAUSTED)
    assert not gt.may_retry("SubmitGrasp", bare) and gt.may_retry("GetJob", bare) and gt.may_retry("WatchJob", bare)
    assert gt.may_retry("SubmitGrasp", hinted) and gt.may_retry("SubmitGrasp", full)
    assert not gt.may_retry("SubmitGrasp", too_big) and not gt.may_retry("GetJob", _Failed(grpc.StatusCode.NOT_FOUND))
    assert isinstance(gt.error_of(bare), Unavailable) and isinstance(gt.error_of(full), QueueFull)
    assert gt.error_of(too_big).status == 413 and isinstance(gt.error_of(too_big), InvalidInput)
    assert isinstance(gt.error_of(_Failed(grpc.StatusCode.DEADLINE_EXCEEDED)), CallTimeout)
    assert "another version" in str(gt.error_of(_Failed(grpc.StatusCode.UNIMPLEMENTED)))


def test_the_same_grasp_and_maps_over_both_transports(svc, box_cloud, tmp_path):
    opts = dict(seed=4, joints=True, trajectory=True, finger_weights={"pinky": 0.0}, **SMALL)
    with GraspClient(svc.base) as http, GraspClient(svc.grpc_target, transport="grpc") as rpc:
        a, b = http.grasp(box_cloud, **opts), rpc.grasp(box_cloud, **opts)
        assert a.job_id != b.job_id
        # The whole result, field by field, but for how long it took.
        ra, rb = dict(a.raw), dict(b.raw)
        assert set(ra.pop("timings")) == set(rb.pop("timings")) >= {"total_s", "optimize_s"}
        assert rb.keys() == ra.keys()
        for key in ra:
            assert _same(rb[key], ra[key]), key
        assert b.trajectory.shape == a.trajectory.shape and b.trajectory.dtype == np.float32
        assert b.finger_weights["pinky"] == 0.0 and b.hand_model["name"] == "builtin"
        np.testing.assert_array_equal(b.faces, a.faces)
        # A result over gRPC writes the same OBJ.
        np.testing.assert_allclose(
            trimesh.load(b.save_obj(tmp_path / "b.obj"), process=False).vertices, a.vertices, atol=1e-5
        )
        ma, mb = http.contact_maps(box_cloud, n_samples=2, seed=9), rpc.contact_maps(box_cloud, n_samples=2, seed=9)
        np.testing.assert_array_equal(mb.labels, ma.labels)
        assert mb.labels.shape == (2, 500) and mb.fingers == ma.fingers and mb.seed == 9


def test_a_camera_and_a_table_over_both_transports(svc, box_cloud):
    """The same scene options reach DCoG over HTTP and gRPC, and give the same grasp."""
    seen = box_cloud[box_cloud[:, 0] > 0.0]
    scene = dict(camera=[0.5, 0.0, 0.1], support_plane=([0, 0, 1], [0, 0, -0.04]), remove_outliers=False)
    with GraspClient(svc.base) as http, GraspClient(svc.grpc_target, transport="grpc") as rpc:
        a, b = (c.grasp(seen, seed=2, **scene, **SMALL) for c in (http, rpc))
        assert a.plane_clearance is not None and a.plane_clearance >= -0.002 - 1e-9
        assert b.plane_clearance == pytest.approx(a.plane_clearance, abs=1e-9)
        assert [c.plane_clearance for c in b.candidates] == pytest.approx([c.plane_clearance for c in a.candidates])
        np.testing.assert_allclose(b.transl, a.transl, atol=1e-9)
        ma, mb = (c.contact_maps(seen, seed=1, camera=scene["camera"]) for c in (http, rpc))
        np.testing.assert_array_equal(mb.labels, ma.labels)
        assert ma.labels.shape == (1, len(seen))
        with pytest.raises(InvalidInput) as e:
            rpc.grasp(seen, support_plane=([0, 0, 0], [0, 0, 0]), **SMALL)
        assert e.value.field == "support_plane.normal"
    with pytest.raises(ValueError, match="camera needs 3 numbers"):
        GraspOptions(camera=[1.0, 2.0]).body()


def _same(x, y) -> bool:
    """Equal JSON values, floats to 1e-9 (float32 trajectories to their precision)."""
    if isinstance(x, dict) and isinstance(y, dict):
        return x.keys() == y.keys() and all(_same(x[k], y[k]) for k in x)
    if isinstance(x, list) and isinstance(y, list):
        return len(x) == len(y) and all(_same(u, v) for u, v in zip(x, y, strict=True))
    if isinstance(x, float) or isinstance(y, float):
        return x == pytest.approx(y, rel=1e-6, abs=1e-9)
    return x == y


def test_mesh_trimesh_and_npy_inputs(svc, box_stl, box_cloud, tmp_path):
    (tmp_path / "box.stl").write_bytes(box_stl)
    np.save(tmp_path / "cloud.npy", box_cloud)
    with GraspClient(svc.grpc_target, transport="grpc") as gc:
        r1 = gc.grasp(tmp_path / "box.stl", units="mm", **SMALL)
        assert r1.units == "mm" and 100 < np.ptp(r1.vertices, axis=0).max() < 250
        r2 = gc.grasp(trimesh.creation.box((0.06, 0.05, 0.08)), **SMALL)
        assert r2.units == "m" and 0.1 < np.ptp(r2.vertices, axis=0).max() < 0.25
        maps = gc.contact_maps(tmp_path / "cloud.npy", seed=5)
        assert (maps.labels == gc.contact_maps(box_cloud, seed=5).labels).mean() > 0.99


def test_progress_from_the_stream_cancel_and_timeout(svc, box_cloud):
    seen = []
    with GraspClient(svc.grpc_target, transport="grpc") as gc:
        gc.grasp(box_cloud, iterations=200, directions=2, progress=lambda f, job: seen.append(f))
        assert len(seen) > 2 and seen == sorted(seen) and seen[-1] == 1.0
        job = gc.submit(box_cloud, **LONG)
        assert job.state in ("queued", "running")
        with pytest.raises(GraspTimeout) as e:
            gc.result(job.id, timeout=1.0)
        assert e.value.job_id == job.id and gc.job(job.id).state in ("queued", "running")  # still there
        gc.cancel(job.id)
        with pytest.raises(JobCancelled):
            gc.result(job.id, timeout=60)
        # No time left: a job that has ended still gives its result.
        done = gc.submit(box_cloud, **SMALL)
        gc.result(done.id, timeout=60)
        assert gc.result(done.id, timeout=0).job_id == done.id


def test_typed_errors_name_the_proto_field(svc, box_cloud):
    with GraspClient(svc.grpc_target, transport="grpc") as gc:
        with pytest.raises(InvalidInput) as e:
            gc.grasp(box_cloud[:10])
        assert e.value.status == 422 and e.value.field == "cloud" and "64" in e.value.detail
        assert e.value.problem["grpc_code"] == "INVALID_ARGUMENT" and not e.value.detail.startswith("cloud:")
        with pytest.raises(InvalidInput) as e:
            gc.grasp(box_cloud, finger_weights={"ring": 101})
        assert e.value.field == "finger_weights.ring"
        with pytest.raises(InvalidInput) as e:
            gc.submit(box_cloud, iterations=0)
        assert e.value.field == "iterations"
        with pytest.raises(NotFound):
            gc.job("0123456789abcdef")
        with pytest.raises(ValueError, match="unknown fingers"):
            gc.submit(box_cloud, finger_weights={"toe": 1.0})
        with pytest.raises(ValueError, match="^n_samples: "):
            gc.submit(box_cloud, n_samples=2**40)
        with pytest.raises(GraspClientError, match="no gRPC method"):
            gc.info()
        with pytest.raises(GraspClientError, match="no gRPC method"):
            gc.hand_mesh("whatever")


def test_retries_on_a_full_queue_then_gives_up(start_service, box_cloud):
    s = start_service(queue_depth=1)
    with GraspClient(s.grpc_target, transport="grpc", retry=QUICK) as gc:
        running = gc.submit(box_cloud, **LONG)
        deadline = time.monotonic() + 60
        while gc.job(running.id).state != "running":
            assert time.monotonic() < deadline, "the job never started"
            time.sleep(0.05)
        queued = gc.submit(box_cloud, **LONG)
        with pytest.raises(QueueFull) as e:
            gc.submit(box_cloud, **SMALL)
        assert e.value.retry_after >= 1 and grpc_calls(s, "SubmitGrasp", "RESOURCE_EXHAUSTED") == 3
        gc.cancel(queued.id)
        gc.cancel(running.id)


def test_api_key_readiness_and_an_absent_server(start_service, box_cloud):
    s = start_service(env={"GRAINGRASP_API_KEYS": "sdk-key"})
    with GraspClient(s.grpc_target, transport="grpc") as gc:
        assert gc.ready()  # health needs no key
        with pytest.raises(Unauthorized):
            gc.contact_maps(box_cloud)
    with GraspClient(s.grpc_target, transport="grpc", api_key="sdk-key") as gc:
        assert gc.contact_maps(box_cloud).labels.shape == (1, 500)
    with socket.socket() as sock:  # a port nothing listens on
        sock.bind(("127.0.0.1", 0))
        closed = f"127.0.0.1:{sock.getsockname()[1]}"
    with GraspClient(closed, transport="grpc", retry=QUICK, timeout=5) as gc:
        assert not gc.ready()
        with pytest.raises(Unavailable):
            gc.contact_maps(box_cloud)


def test_async_client_over_grpc(svc, box_cloud):
    async def go():
        async with AsyncGraspClient(svc.grpc_target, transport="grpc") as gc:
            assert await gc.ready()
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


def test_an_async_client_made_outside_a_loop_serves_several(svc, box_cloud):
    gc = AsyncGraspClient(svc.grpc_target, transport="grpc")  # no event loop runs here yet

    async def once():
        return (await gc.contact_maps(box_cloud, seed=3)).labels

    first, second = asyncio.run(once()), asyncio.run(once())  # two loops, one client
    np.testing.assert_array_equal(first, second)
    asyncio.run(gc.aclose())


def test_the_watch_survives_a_server_restart(start_service, box_cloud):
    """SIGTERM mid-job: the service stops, the job runs again after the restart, and the client's
    watch, broken off meanwhile, is opened again and returns the result."""
    s = start_service()
    patient = RetryPolicy(attempts=30, backoff_s=0.5, max_backoff_s=2.0)
    seen: list[float] = []
    out: dict = {}
    with GraspClient(s.grpc_target, transport="grpc", retry=patient) as gc:
        # Long enough that its second half outlasts the shutdown (uvicorn waits up to 5 s for requests);
        # two maps, so that the first half is the first map's whole run.
        job = gc.submit(box_cloud, iterations=1500, directions=4, n_samples=2)

        def wait():
            try:
                out["result"] = gc.result(job.id, timeout=240, progress=lambda f, j: seen.append(f))
            except Exception as exc:  # noqa: BLE001 (reported below)
                out["error"] = exc

        waiter = threading.Thread(target=wait)
        waiter.start()
        deadline = time.monotonic() + 120
        # Half done: the job, run again after the restart, can't pass that before the watch reopens.
        while not seen or max(seen) < 0.5:
            assert time.monotonic() < deadline, f"no progress before the restart: {seen}"
            time.sleep(0.05)
        s.stop()
        before = max(seen)
        assert before < 1.0, "the job ended before the service stopped: it is too short for this test"
        s.start(keep_ports=True)
        waiter.join(240)
    assert "error" not in out, out.get("error")
    assert out["result"].job_id == job.id and seen[-1] == 1.0
    # The job started over after the restart, and the reopened watch reported it.
    after = seen[seen.index(before) + 1 :]
    assert any(f < before for f in after), (before, after[:5])


class _EarlyEndingProxy:
    """A gRPC proxy to the real service that forwards every call as bytes, except that its first
    ``early`` WatchJob streams end cleanly (status OK) after ``keep`` messages, as a server that
    stops watching before the job has ended would. The answers are the real service's."""

    SERVICE = "graingrasp.v1.GraspService"

    def __init__(self, target: str, early: int, keep: int = 1):
        from concurrent import futures

        self.early, self.keep, self.watches = early, keep, 0
        self._lock = threading.Lock()
        self._up = grpc.insecure_channel(target)
        handlers = {
            name: grpc.unary_unary_rpc_method_handler(self._unary(name))
            for name in ("ContactMaps", "Grasp", "SubmitGrasp", "GetJob", "CancelJob")
        }
        handlers["WatchJob"] = grpc.unary_stream_rpc_method_handler(self._watch)
        self.server = grpc.server(futures.ThreadPoolExecutor(max_workers=4))
        self.server.add_generic_rpc_handlers((grpc.method_handlers_generic_handler(self.SERVICE, handlers),))
        self.target = f"127.0.0.1:{self.server.add_insecure_port('127.0.0.1:0')}"
        self.server.start()

    def _unary(self, name):
        call = self._up.unary_unary(f"/{self.SERVICE}/{name}")

        def forward(request: bytes, context):
            try:
                return call(request, metadata=context.invocation_metadata())
            except grpc.RpcError as exc:
                context.abort(exc.code(), exc.details())

        return forward

    def _watch(self, request: bytes, context):
        with self._lock:
            self.watches += 1
            cut = self.watches <= self.early
        if cut and self.keep == 0:
            return
        stream = self._up.unary_stream(f"/{self.SERVICE}/WatchJob")(request, metadata=context.invocation_metadata())
        for n, message in enumerate(stream, 1):
            yield message
            if cut and n == self.keep:
                stream.cancel()
                return

    def close(self):
        self.server.stop(None)
        self._up.close()


def test_a_watch_that_ends_cleanly_before_the_job_is_opened_again(svc, box_cloud):
    """The stream ends with OK while the job is still running: the client opens it again (sync and
    async) and returns the real result."""
    proxy = _EarlyEndingProxy(svc.grpc_target, early=2)
    try:
        with GraspClient(proxy.target, transport="grpc", retry=QUICK) as gc:
            job = gc.submit(box_cloud, iterations=400, directions=2)
            result = gc.result(job.id, timeout=120)
            assert result.job_id == job.id and result.hand_pose.shape == (45,)
            assert proxy.watches == 3  # two cut short, the third saw the end
            # Every stream cut after a message: a view each time, so the client goes on (it then
            # polls at the policy's shortest pause) and still gets the end.
            proxy.early, proxy.watches = 10**6, 0
            again = gc.grasp(box_cloud, iterations=400, directions=2, seed=1, timeout=120)
            assert again.hand_pose.shape == (45,) and proxy.watches >= 2

        proxy.early, proxy.watches = 1, 0

        async def go():
            async with AsyncGraspClient(proxy.target, transport="grpc", retry=QUICK) as ac:
                j = await ac.submit(box_cloud, iterations=400, directions=2, seed=2)
                return await ac.result(j.id, timeout=120)

        assert asyncio.run(go()).hand_pose.shape == (45,) and proxy.watches == 2
    finally:
        proxy.close()


def test_a_watch_that_keeps_ending_with_nothing_is_reported(svc, box_cloud):
    """Streams that end at once, with no message, count as breaks: after the retry policy's attempts
    the client says so, and the job is left running on the server."""
    proxy = _EarlyEndingProxy(svc.grpc_target, early=10**6, keep=0)
    try:
        with GraspClient(proxy.target, transport="grpc", retry=QUICK) as gc:
            job = gc.submit(box_cloud, **LONG)
            try:
                with pytest.raises(GraspClientError, match="kept ending early; the job is still on the server"):
                    gc.result(job.id, timeout=60)
                assert proxy.watches == QUICK.attempts
                assert gc.job(job.id).state in ("queued", "running")
            finally:
                gc.cancel(job.id)
    finally:
        proxy.close()


def test_a_depth_image_over_both_transports(svc):
    from tests.model.io.test_depth import K, render

    lo, hi = np.array([-0.035, 0.02, 0.66]), np.array([0.035, 0.1, 0.74])
    depth = render(lo, hi).astype(np.float32)  # metres
    intr = (K.fx, K.fy, K.cx, K.cy)
    with GraspClient(svc.base) as http, GraspClient(svc.grpc_target, transport="grpc") as rpc:
        a, b = (c.grasp_depth(depth, intr, seed=1, **SMALL) for c in (http, rpc))
        assert a.plane_clearance >= -0.002 - 1e-9 and b.plane_clearance == pytest.approx(a.plane_clearance, abs=1e-9)
        np.testing.assert_allclose(b.transl, a.transl, atol=1e-9)
        assert np.linalg.norm(a.transl - (lo + hi) / 2) < 0.2 and a.notes == b.notes
        ma, mb = (c.contact_maps(depth_input(depth, intr)) for c in (http, rpc))
        np.testing.assert_array_equal(mb.labels, ma.labels)
        assert mb.notes == ma.notes and any("table plane was fitted" in n for n in mb.notes)
        with pytest.raises(InvalidInput) as e:
            rpc.grasp_depth(depth, (0, 500, 160, 120), **SMALL)
        assert e.value.field == "cloud.depth.intrinsics.fx"
        with pytest.raises(InvalidInput) as e:
            http.grasp_depth(depth, intr, mask=np.ones((4, 4)), **SMALL)
        assert e.value.field == "mask"
