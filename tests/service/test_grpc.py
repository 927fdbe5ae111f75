"""The gRPC API end to end against a real `graingrasp serve` (one worker, free ports), with a plain
synchronous grpc client as a caller would use it."""

from __future__ import annotations

import io
import time

import grpc
import numpy as np
import pytest
import torch
from grpc_health.v1 import health_pb2, health_pb2_grpc
from grpc_reflection.v1alpha.proto_reflection_descriptor_database import ProtoReflectionDescriptorDatabase

from model.hand.asset import load_hand_asset
from model.hand.layer import HandLayer
from model.hand.topology import FINGERS
from service.grpc import generate
from service.grpc import graingrasp_pb2 as pb
from service.grpc import graingrasp_pb2_grpc as pb_grpc
from tests.harness import http_json

SMALL = {"iterations": 30, "directions": 2}
#: A job that would run for minutes: only ever cancelled.
LONG = {"iterations": 5000, "directions": 6, "n_samples": 4}
State = pb.Job.State


@pytest.fixture(scope="module")
def hand():
    return load_hand_asset("builtin")


@pytest.fixture(scope="module")
def stub(shared_service):
    with grpc.insecure_channel(shared_service.grpc_target) as channel:
        yield pb_grpc.GraspServiceStub(channel)


def cloud(points: np.ndarray, units: str = "") -> pb.Cloud:
    return pb.Cloud(points=pb.Points(xyz=np.asarray(points, dtype=np.float64).ravel().tolist()), units=units)


def grasp_request(points: np.ndarray, **kw) -> pb.GraspRequest:
    return pb.GraspRequest(cloud=cloud(points), **kw)


def npy_bytes(a: np.ndarray) -> bytes:
    buf = io.BytesIO()
    np.save(buf, a)
    return buf.getvalue()


def rpc_error(call, request, **kw) -> grpc.RpcError:
    with pytest.raises(grpc.RpcError) as info:
        call(request, timeout=60, **kw)
    return info.value


def wait_until(stub, job_id: str, states: set[int], timeout: float = 60) -> pb.Job:
    """Poll GetJob until the job is in one of ``states``."""
    deadline = time.time() + timeout
    while time.time() < deadline:
        job = stub.GetJob(pb.JobRef(id=job_id), timeout=10)
        if job.state in states:
            return job
        time.sleep(0.05)
    raise AssertionError(f"job {job_id} still {State.Name(job.state)} after {timeout} s")


def test_generated_code_is_current(tmp_path):
    """The committed *_pb2*.py are exactly what the pinned grpcio-tools makes of the committed proto."""
    written = generate.generate(tmp_path)
    assert [p.relative_to(tmp_path) for p in written] == list(generate.GENERATED)
    for rel in generate.GENERATED:
        assert (tmp_path / rel).read_bytes() == (generate.REPO / rel).read_bytes(), f"{rel} is stale: run make proto"
    # A package import, so the stubs work from an installed wheel, not only from service/grpc/.
    assert "from service.grpc import graingrasp_pb2 as" in (generate.REPO / generate.GENERATED[2]).read_text()


def test_contact_maps_from_points_f32le_and_npy_agree(stub, box_cloud, hand):
    a = stub.ContactMaps(pb.ContactMapsRequest(cloud=cloud(box_cloud), n_samples=3, seed=7), timeout=60)
    labels = np.array([m.labels for m in a.maps])
    assert labels.shape == (3, 500) and labels.min() >= 0 and labels.max() <= 5
    assert list(a.fingers) == ["none", "thumb", "index", "middle", "ring", "pinky"]
    assert a.source == "cvae" and a.seed == 7
    assert (a.hand_model.name, a.hand_model.hash) == ("builtin", hand.hash)
    # Samples of z differ and fingers touch the object; the seed reproduces the maps.
    assert (labels > 0).sum() > 0 and not np.array_equal(labels[0], labels[1])
    assert stub.ContactMaps(pb.ContactMapsRequest(cloud=cloud(box_cloud), n_samples=3, seed=7), timeout=60) == a
    f32 = pb.Cloud(f32le=box_cloud.astype("<f4").tobytes())
    b = stub.ContactMaps(pb.ContactMapsRequest(cloud=f32, n_samples=3, seed=7), timeout=60)
    assert (np.array([m.labels for m in b.maps]) == labels).mean() > 0.99  # float32 rounding only
    npy = pb.Cloud(file=pb.MeshFile(data=npy_bytes(box_cloud), format="npy"))
    c = stub.ContactMaps(pb.ContactMapsRequest(cloud=npy, n_samples=3, seed=7), timeout=60)
    assert [list(m.labels) for m in c.maps] == labels.tolist()
    # Unset n_samples and seed are the HTTP defaults: one map, seed 0.
    d = stub.ContactMaps(pb.ContactMapsRequest(cloud=cloud(box_cloud)), timeout=60)
    assert len(d.maps) == 1 and d.seed == 0


def test_grasp_waits_and_returns_a_hand_its_mano_parameters_reproduce(stub, box_cloud, hand):
    req = grasp_request(box_cloud, seed=3, returns=pb.ReturnFields(vertices=True, faces=True, joints=True), **SMALL)
    job, call = stub.Grasp.with_call(req, timeout=120)
    assert job.state == State.STATE_SUCCEEDED and job.attempts == 1 and job.kind == "grasp"
    assert dict(call.initial_metadata())["job-id"] == job.id
    assert job.created_at <= job.started_at <= job.finished_at
    assert not job.HasField("error")
    r = job.result
    assert (r.hand_model.name, r.hand_model.hash) == ("builtin", hand.hash)
    assert r.units == "m" and r.mano_units == "m"
    m = r.mano
    assert [len(m.global_orient), len(m.hand_pose), len(m.betas), len(m.transl)] == [3, 45, 10, 3]
    # Two directions a map; one drawn map whose grasps hold no natural answer draws a second.
    maps = 2 if any("a second map was drawn" in n for n in r.notes) else 1
    ranks = [c.rank for c in r.candidates]
    assert ranks == list(range(2 * maps)) and r.candidates[0].mano == m
    assert (r.chosen.sample, r.chosen.direction) == (r.candidates[0].sample, r.candidates[0].direction)
    holds = [c.hold_probability for c in r.candidates if c.sample == r.chosen.sample]
    assert holds == sorted(holds, reverse=True)  # the hold head chose the answer
    for c in r.candidates:
        assert c.HasField("classifier_probability") and 0.0 < c.classifier_probability < 1.0
        assert c.HasField("hold_probability") and 0.0 < c.hold_probability < 1.0
        assert c.tip_distance_mm.thumb >= 0 and c.penetrating_points >= 0
    verts = np.array(r.vertices).reshape(-1, 3)
    assert verts.shape == (hand.num_vertices, 3)
    np.testing.assert_array_equal(np.array(r.faces).reshape(-1, 3), hand.faces)
    assert len(r.joints) == 21 * 3 and not r.HasField("trajectory")
    layer = HandLayer(hand, dtype=torch.float64)
    mano = {
        k: torch.tensor([list(getattr(m, k))], dtype=torch.float64)
        for k in ("global_orient", "hand_pose", "betas", "transl")
    }
    out = layer(**mano, return_normals=False)
    np.testing.assert_allclose(out.vertices[0].numpy(), verts, atol=1e-6)
    assert r.contact_map.source == "geometric" and len(r.contact_map.labels) == 500
    assert r.contact_map.sample == r.chosen.sample
    assert len(r.contact_maps) == (0 if maps == 1 else 2)  # one map: the used map is all there is
    assert set(r.timings) >= {"total_s", "optimize_s", "queued_s"}
    # A finger the predicted map gives no points drops out (weight 0); the others keep 1.
    present = {f: float(c in r.contact_map.labels) for c, f in enumerate(FINGERS, start=1)}
    assert {f: getattr(r.finger_weights, f) for f in FINGERS} == present and sum(present.values()) > 0


def test_mesh_file_in_millimetres_with_vertices_only(stub, box_stl):
    req = pb.GraspRequest(
        cloud=pb.Cloud(file=pb.MeshFile(data=box_stl, format=".STL"), units="mm"),
        returns=pb.ReturnFields(vertices=True, trajectory=True),
        **SMALL,
    )
    job = stub.Grasp(req, timeout=120)
    assert job.state == State.STATE_SUCCEEDED, job.error
    r = job.result
    verts = np.array(r.vertices).reshape(-1, 3)
    assert r.units == "mm" and r.mano_units == "m"
    # The hand is about 18 cm long: in millimetres its extent is over 100.
    assert 100 < np.ptp(verts, axis=0).max() < 250
    assert np.abs(np.array(r.mano.transl)).max() < 1.0  # MANO stays metric
    # Asked for vertices and trajectory only: no faces or joints.
    assert len(r.faces) == 0 and len(r.joints) == 0
    t = r.trajectory
    # Every 10 iterations (the start included, so 3 or 4 frames for 30), each the whole hand.
    assert 3 <= t.steps <= 4 and t.vertices == len(verts) and len(t.xyz) == t.steps * t.vertices * 3
    frames = np.array(t.xyz).reshape(t.steps, t.vertices, 3)
    assert 100 < np.ptp(frames[-1], axis=0).max() < 250


def test_submit_then_poll_trims_the_result(stub, box_cloud):
    job = stub.SubmitGrasp(grasp_request(box_cloud, iterations=40, directions=2), timeout=60)
    assert job.state in (State.STATE_QUEUED, State.STATE_RUNNING) and not job.HasField("result")
    assert not job.HasField("finished_at")
    done = wait_until(stub, job.id, {State.STATE_SUCCEEDED, State.STATE_FAILED})
    assert done.state == State.STATE_SUCCEEDED and done.id == job.id and done.created_at == job.created_at
    r = done.result
    # Nothing asked for: no vertices, faces, joints or trajectory.
    assert (len(r.vertices), len(r.faces), len(r.joints), r.HasField("trajectory")) == (0, 0, 0, False)
    maps = 2 if any("a second map was drawn" in n for n in r.notes) else 1
    assert len(r.candidates) == 2 * maps and len(r.mano.hand_pose) == 45


def test_watch_streams_progress_until_the_job_ends(stub, box_cloud):
    job = stub.SubmitGrasp(grasp_request(box_cloud, iterations=40, directions=3, seed=5), timeout=60)
    messages = list(stub.WatchJob(pb.JobRef(id=job.id), timeout=120))
    assert messages[0].id == job.id and all(m.id == job.id for m in messages)
    done = [m.progress.done for m in messages if m.HasField("progress")]
    # One drawn map: the total counts the second map it may draw (40 iterations each).
    assert done and done == sorted(done) and done[-1] == 80 and len(set(done)) >= 2
    assert all(m.progress.total == 80 for m in messages if m.HasField("progress"))
    # Only the last message is the ended job, and it carries the result.
    assert [m.state for m in messages].count(State.STATE_SUCCEEDED) == 1
    r = messages[-1].result
    maps = 2 if any("a second map was drawn" in n for n in r.notes) else 1
    assert messages[-1].state == State.STATE_SUCCEEDED and len(r.candidates) == 3 * maps
    # Watching an ended job answers it once.
    again = list(stub.WatchJob(pb.JobRef(id=job.id), timeout=30))
    assert len(again) == 1 and again[0].state == State.STATE_SUCCEEDED


def test_cancel_a_running_job(stub, box_cloud):
    job = stub.SubmitGrasp(grasp_request(box_cloud, **LONG), timeout=60)
    stream = stub.WatchJob(pb.JobRef(id=job.id), timeout=120)
    # Wait for the worker to report progress: then it is surely running.
    next(m for m in stream if m.HasField("progress"))
    cancelled = stub.CancelJob(pb.JobRef(id=job.id), timeout=30)
    assert cancelled.cancel_requested or cancelled.state == State.STATE_CANCELLED
    last = list(stream)[-1]
    assert last.state == State.STATE_CANCELLED and last.error.type == "Cancelled"
    assert last.progress.done < LONG["iterations"] and not last.HasField("result")
    # Cancelling an ended job leaves it as it is.
    assert stub.CancelJob(pb.JobRef(id=job.id), timeout=30).state == State.STATE_CANCELLED


def test_grasp_deadline_leaves_the_job_findable(stub, box_cloud):
    # A short wait answers the job as it is, running.
    job = stub.Grasp(grasp_request(box_cloud, wait_s=0.5, **LONG), timeout=60)
    assert job.state in (State.STATE_QUEUED, State.STATE_RUNNING)
    stub.CancelJob(pb.JobRef(id=job.id), timeout=30)
    # A caller whose deadline passes first still got the job's id, and the job goes on.
    future = stub.Grasp.future(grasp_request(box_cloud, **LONG), timeout=3)
    with pytest.raises(grpc.RpcError) as info:
        future.result()
    assert info.value.code() == grpc.StatusCode.DEADLINE_EXCEEDED
    job_id = dict(future.initial_metadata())["job-id"]
    assert stub.GetJob(pb.JobRef(id=job_id), timeout=30).state == State.STATE_RUNNING
    stub.CancelJob(pb.JobRef(id=job_id), timeout=30)
    assert wait_until(stub, job_id, {State.STATE_CANCELLED}).error.type == "Cancelled"


def _bad(points: np.ndarray, **kw) -> pb.GraspRequest:
    return grasp_request(points, **{**SMALL, **kw})


def _nan(points: np.ndarray) -> np.ndarray:
    p = points.copy()
    p[17, 1] = np.nan
    return p


BAD_GRASPS = {
    "too few points": (lambda p: _bad(p[:10]), "cloud", "10 rows"),
    "NaN": (lambda p: _bad(_nan(p)), "cloud", "NaN"),
    "all fingers zero": (
        lambda p: _bad(p, finger_weights=pb.FingerWeights(thumb=0, index=0, middle=0, ring=0, pinky=0)),
        "finger_weights",
        "all zero",
    ),
    "finger weight too big": (
        lambda p: _bad(p, finger_weights=pb.FingerWeights(ring=101)),
        "finger_weights.ring",
        "0..100",
    ),
    "contact map length": (lambda p: _bad(p, contact_map=[1, 2, 3, 4, 5] * 2), "contact_map", "10 labels"),
    "corrupt mesh": (
        lambda p: pb.GraspRequest(cloud=pb.Cloud(file=pb.MeshFile(data=b"solid nope\x00\xff" * 7, format="ply"))),
        "cloud.file",
        "ply",
    ),
    "unknown file format": (
        lambda p: pb.GraspRequest(cloud=pb.Cloud(file=pb.MeshFile(data=b"x", format="step"))),
        "cloud.file.format",
        "step",
    ),
    "no cloud": (lambda p: pb.GraspRequest(iterations=30), "cloud", "no cloud"),
    "xyz not triples": (
        lambda p: pb.GraspRequest(cloud=pb.Cloud(points=pb.Points(xyz=[0.0] * 301))),
        "cloud.points.xyz",
        "301 values",
    ),
    "f32le not triples": (lambda p: pb.GraspRequest(cloud=pb.Cloud(f32le=b"\x00" * 13)), "cloud.f32le", "13 bytes"),
    "bad units": (lambda p: pb.GraspRequest(cloud=cloud(p, units="inch")), "cloud.units", "inch"),
    "iterations 0": (lambda p: _bad(p, iterations=0), "iterations", "1..5000"),
    "too many directions": (lambda p: grasp_request(p, directions=33), "directions", "1..32"),
    "negative seed": (lambda p: _bad(p, seed=-1), "seed", "-1"),
    "wait beyond the limit": (lambda p: _bad(p, wait_s=601), "wait_s", "601"),
}


@pytest.mark.parametrize("case", list(BAD_GRASPS))
def test_bad_grasp_requests_are_invalid_argument_naming_the_field(stub, box_cloud, case):
    make, field, words = BAD_GRASPS[case]
    err = rpc_error(stub.Grasp, make(box_cloud))
    assert err.code() == grpc.StatusCode.INVALID_ARGUMENT, err.details()
    assert err.details().startswith(f"{field}: ") and words in err.details()
    assert dict(err.trailing_metadata())["field"] == field


def test_submit_refuses_a_wait_and_contact_maps_checks_its_input(stub, box_cloud):
    err = rpc_error(stub.SubmitGrasp, _bad(box_cloud, wait_s=5))
    assert err.code() == grpc.StatusCode.INVALID_ARGUMENT and err.details().startswith("wait_s: ")
    err = rpc_error(stub.ContactMaps, pb.ContactMapsRequest(cloud=cloud(box_cloud), n_samples=17))
    assert (
        err.code() == grpc.StatusCode.INVALID_ARGUMENT
        and err.details() == "n_samples: n_samples must be in 1..16, got 17"
    )
    err = rpc_error(stub.ContactMaps, pb.ContactMapsRequest(cloud=cloud(box_cloud[:3])))
    # The checks shared with HTTP say "points"; gRPC names the proto's field.
    assert err.code() == grpc.StatusCode.INVALID_ARGUMENT and dict(err.trailing_metadata())["field"] == "cloud"


def test_unknown_job_is_not_found(stub):
    ref = pb.JobRef(id="0123456789abcdef")
    for call in (stub.GetJob, stub.CancelJob):
        err = rpc_error(call, ref)
        assert err.code() == grpc.StatusCode.NOT_FOUND and "0123456789abcdef" in err.details()
    with pytest.raises(grpc.RpcError) as info:
        list(stub.WatchJob(ref, timeout=30))
    assert info.value.code() == grpc.StatusCode.NOT_FOUND


def test_health_and_reflection(shared_service):
    with grpc.insecure_channel(shared_service.grpc_target) as channel:
        health = health_pb2_grpc.HealthStub(channel)
        for service in ("", "graingrasp.v1.GraspService"):
            reply = health.Check(health_pb2.HealthCheckRequest(service=service), timeout=10)
            assert reply.status == health_pb2.HealthCheckResponse.SERVING
        with pytest.raises(grpc.RpcError) as info:
            health.Check(health_pb2.HealthCheckRequest(service="no.such.Service"), timeout=10)
        assert info.value.code() == grpc.StatusCode.NOT_FOUND
        db = ProtoReflectionDescriptorDatabase(channel)
        services = set(db.get_services())
        assert {"graingrasp.v1.GraspService", "grpc.health.v1.Health"} <= services
        # The whole proto comes back, so a client without our files can call it (grpcurl does).
        proto = db.FindFileContainingSymbol("graingrasp.v1.GraspService")
        assert proto.name == "service/grpc/graingrasp.proto" and proto.package == "graingrasp.v1"
        assert [m.name for m in proto.service[0].method] == [
            "ContactMaps",
            "Grasp",
            "SubmitGrasp",
            "GetJob",
            "CancelJob",
            "WatchJob",
        ]


def _metrics(service) -> str:
    st, _, text = http_json("GET", service.url("/metrics"))
    assert st == 200
    return text.decode() if isinstance(text, bytes) else str(text)


def test_calls_are_counted_in_metrics(shared_service, stub, box_cloud):
    stub.ContactMaps(pb.ContactMapsRequest(cloud=cloud(box_cloud)), timeout=60)
    rpc_error(stub.GetJob, pb.JobRef(id="nope"))
    # A watcher that goes away mid-stream ends its call on the server (counted CANCELLED); the job goes on.
    job = stub.SubmitGrasp(grasp_request(box_cloud, **LONG), timeout=60)
    stream = stub.WatchJob(pb.JobRef(id=job.id), timeout=60)
    assert next(stream).id == job.id
    stream.cancel()
    cancelled_watch = 'graingrasp_grpc_requests_total{code="CANCELLED",method="WatchJob"}'
    deadline = time.time() + 10
    while cancelled_watch not in (text := _metrics(shared_service)) and time.time() < deadline:
        time.sleep(0.1)
    assert cancelled_watch in text
    assert stub.GetJob(pb.JobRef(id=job.id), timeout=30).state in (State.STATE_QUEUED, State.STATE_RUNNING)
    stub.CancelJob(pb.JobRef(id=job.id), timeout=30)
    assert 'graingrasp_grpc_requests_total{code="OK",method="ContactMaps"}' in text
    assert 'graingrasp_grpc_requests_total{code="NOT_FOUND",method="GetJob"}' in text
    assert 'graingrasp_grpc_requests_total{code="INVALID_ARGUMENT",method="Grasp"}' in text


def test_api_keys(start_service, box_cloud):
    s = start_service(env={"GRAINGRASP_API_KEYS": "k1,k2"})
    with grpc.insecure_channel(s.grpc_target) as channel:
        stub = pb_grpc.GraspServiceStub(channel)
        req = pb.ContactMapsRequest(cloud=cloud(box_cloud))
        err = rpc_error(stub.ContactMaps, req)
        assert err.code() == grpc.StatusCode.UNAUTHENTICATED and "x-api-key" in err.details()
        err = rpc_error(stub.ContactMaps, req, metadata=(("x-api-key", "k3"),))
        assert err.code() == grpc.StatusCode.UNAUTHENTICATED and err.details() == "the API key is wrong"
        assert len(stub.ContactMaps(req, timeout=60, metadata=(("x-api-key", "k1"),)).maps) == 1
        err = rpc_error(stub.GetJob, pb.JobRef(id="0123456789abcdef"))
        assert err.code() == grpc.StatusCode.UNAUTHENTICATED
        err = rpc_error(stub.GetJob, pb.JobRef(id="0123456789abcdef"), metadata=(("x-api-key", "k1"),))
        assert err.code() == grpc.StatusCode.NOT_FOUND
        # A job belongs to the key that submitted it: another key does not find it.
        k1, k2 = (("x-api-key", "k1"),), (("x-api-key", "k2"),)
        job = stub.SubmitGrasp(grasp_request(box_cloud, **LONG), timeout=60, metadata=k1)
        for call in (stub.GetJob, stub.CancelJob):
            assert rpc_error(call, pb.JobRef(id=job.id), metadata=k2).code() == grpc.StatusCode.NOT_FOUND
        with pytest.raises(grpc.RpcError) as info:
            list(stub.WatchJob(pb.JobRef(id=job.id), timeout=30, metadata=k2))
        assert info.value.code() == grpc.StatusCode.NOT_FOUND
        assert stub.GetJob(pb.JobRef(id=job.id), timeout=30, metadata=k1).id == job.id
        mine = stub.CancelJob(pb.JobRef(id=job.id), timeout=30, metadata=k1)
        assert mine.cancel_requested or mine.state == State.STATE_CANCELLED
        # Health and reflection need no key.
        reply = health_pb2_grpc.HealthStub(channel).Check(health_pb2.HealthCheckRequest(), timeout=10)
        assert reply.status == health_pb2.HealthCheckResponse.SERVING
        assert "graingrasp.v1.GraspService" in ProtoReflectionDescriptorDatabase(channel).get_services()


def test_limits_full_queue_and_message_size_are_resource_exhausted(start_service, box_cloud):
    s = start_service(queue_depth=1, env={"GRAINGRASP_MAX_BODY_BYTES": "65536"})
    with grpc.insecure_channel(s.grpc_target) as channel:
        stub = pb_grpc.GraspServiceStub(channel)
        # 3000 points as doubles are 72 kB: over the service's message limit, as HTTP answers 413.
        big = np.tile(box_cloud, (6, 1))
        err = rpc_error(stub.ContactMaps, pb.ContactMapsRequest(cloud=cloud(big)))
        assert err.code() == grpc.StatusCode.RESOURCE_EXHAUSTED
        assert len(stub.ContactMaps(pb.ContactMapsRequest(cloud=cloud(box_cloud)), timeout=60).maps) == 1
        running = stub.SubmitGrasp(grasp_request(box_cloud, **LONG), timeout=60)
        wait_until(stub, running.id, {State.STATE_RUNNING})
        queued = stub.SubmitGrasp(grasp_request(box_cloud, **LONG), timeout=60)
        assert queued.state == State.STATE_QUEUED
        err = rpc_error(stub.SubmitGrasp, grasp_request(box_cloud, **LONG))
        assert err.code() == grpc.StatusCode.RESOURCE_EXHAUSTED and "queue is full" in err.details()
        assert int(dict(err.trailing_metadata())["retry-after"]) >= 1
        # A queued job is cancelled at once, a running one when its worker next looks.
        assert stub.CancelJob(pb.JobRef(id=queued.id), timeout=30).state == State.STATE_CANCELLED
        stub.CancelJob(pb.JobRef(id=running.id), timeout=30)
        assert wait_until(stub, running.id, {State.STATE_CANCELLED}).state == State.STATE_CANCELLED


def test_left_hand_regions_and_distinct_grasps(stub, box_cloud):
    top = pb.Region(box=pb.Region.Box(min=[-1, -1, 0.0], max=[1, 1, 1]))
    req = grasp_request(
        box_cloud,
        iterations=30,
        directions=2,
        hand="left",
        contact_region=top,
        n_grasps=2,
        returns=pb.ReturnFields(vertices=True),
    )
    job = stub.Grasp(req, timeout=180)
    assert job.state == State.STATE_SUCCEEDED, job.error
    r = job.result
    assert r.hand_model.side == "left" and 1 <= len(r.grasps) <= 2 and r.grasps[0].candidate == 0
    assert len(r.grasps[0].vertices) == len(r.vertices) and list(r.grasps[0].vertices) == list(r.vertices)
    labels = np.array(r.contact_map.labels)
    assert np.all(labels[box_cloud[:, 2] < 0] == 0)
    maps = stub.ContactMaps(pb.ContactMapsRequest(cloud=cloud(box_cloud), hand="left", contact_region=top), timeout=60)
    assert maps.hand_model.side == "left" and np.all(np.array(maps.maps[0].labels)[box_cloud[:, 2] < 0] == 0)
    for bad, field in (
        (grasp_request(box_cloud, hand="both"), "hand"),
        (grasp_request(box_cloud, avoid_region=pb.Region()), "avoid_region"),
        (
            grasp_request(box_cloud, contact_region=pb.Region(sphere=pb.Region.Sphere(center=[1, 1, 1], radius=0.01))),
            "contact_region",
        ),
    ):
        err = rpc_error(stub.SubmitGrasp, bad)
        assert err.code() == grpc.StatusCode.INVALID_ARGUMENT and dict(err.trailing_metadata())["field"] == field


def test_evaluate_a_mesh_file(stub, box_stl, box_cloud):
    req = pb.GraspRequest(
        cloud=pb.Cloud(file=pb.MeshFile(data=box_stl, format="stl"), units="mm"),
        iterations=40,
        directions=2,
        evaluate=True,
    )
    job = stub.Grasp(req, timeout=180)
    assert job.state == State.STATE_SUCCEEDED, job.error
    e = job.result.evaluation
    assert job.result.HasField("evaluation") and job.result.grasps[0].evaluation == e
    assert set(e.hold_displacements_cm) == {"+x", "-x", "+y", "-y", "+z", "-z"} and 0 <= e.hold_directions <= 6
    err = rpc_error(stub.SubmitGrasp, grasp_request(box_cloud, evaluate=True))
    assert err.code() == grpc.StatusCode.INVALID_ARGUMENT and dict(err.trailing_metadata())["field"] == "evaluate"
