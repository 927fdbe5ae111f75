"""Property-based fuzzing of the gRPC API (hypothesis): for every GraspService method, generated
messages (valid and broken clouds, meshes and .npy files, out-of-range numbers, NaNs, junk text)
and raw bytes that may not be a message at all. Every answer must be OK or a status that blames the
request (INVALID_ARGUMENT with the `field` metadata, NOT_FOUND, RESOURCE_EXHAUSTED,
FAILED_PRECONDITION): never UNKNOWN or INTERNAL, never a hang, and no worker may die.

Each test runs against the local pool and against the Celery backend (a worker over a Redis of the
test's own). GRAINGRASP_FUZZ_EXAMPLES sets the examples per test (CI: 25).
"""

from __future__ import annotations

import io
import os

import grpc
import numpy as np
import pytest
import trimesh
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from service.grpc import graingrasp_pb2 as pb
from service.grpc import graingrasp_pb2_grpc as pb_grpc
from tests.harness import SMALL_LIMITS, http_json
from tests.service.conftest import service_on

EXAMPLES = int(os.environ.get("GRAINGRASP_FUZZ_EXAMPLES", "25"))
BLAMES_CALLER = {
    grpc.StatusCode.INVALID_ARGUMENT,
    grpc.StatusCode.NOT_FOUND,
    grpc.StatusCode.RESOURCE_EXHAUSTED,
    grpc.StatusCode.FAILED_PRECONDITION,
}
#: "method CODE" -> calls.
SEEN: dict[str, int] = {}
#: "method field" -> INVALID_ARGUMENT answers naming that field.
FIELDS: dict[str, int] = {}
SUBMITTED: list[str] = []
FUZZ = settings(
    max_examples=EXAMPLES, deadline=None, suppress_health_check=list(HealthCheck), derandomize=True, database=None
)

# Real inputs for the generators to start from, so valid requests (and near misses) are common.
_BOX = trimesh.creation.box((0.08, 0.05, 0.12))
BOX_POINTS = np.asarray(_BOX.sample(300, seed=0), dtype=np.float64)
_buf = io.BytesIO()
np.save(_buf, BOX_POINTS.astype(np.float32))
BOX_NPY = _buf.getvalue()
BOX_STL = _BOX.export(file_type="stl")


@pytest.fixture(scope="module", params=["local", "celery"])
def fuzz_service(request, tmp_path_factory):
    """The service on the local pool, then on a Celery worker (one process) over a Redis of its own:
    the servicer is shared, the job backend behind it differs."""
    tmp = tmp_path_factory.mktemp(f"fuzz_grpc_{request.param}")
    env = {**SMALL_LIMITS, "GRAINGRASP_MESH_SAMPLES": "500"}
    with service_on(request.param, tmp, env) as s:
        yield s


@pytest.fixture(scope="module")
def channel(fuzz_service):
    with grpc.insecure_channel(fuzz_service.grpc_target) as ch:
        yield ch


# ---------------------------------------------------------------- strategies

doubles = st.floats(allow_nan=True, allow_infinity=True)
int32 = st.integers(-(2**31), 2**31 - 1)
int64 = st.integers(-(2**63), 2**63 - 1)


def _mutated(data: bytes) -> st.SearchStrategy[bytes]:
    """The bytes as they are, cut short, or with a run of bytes overwritten."""
    n = len(data)
    return st.one_of(
        st.just(data),
        st.integers(0, n).map(lambda k: data[:k]),
        st.tuples(st.integers(0, n - 1), st.binary(min_size=1, max_size=16)).map(
            lambda t: data[: t[0]] + t[1] + data[t[0] + len(t[1]) :]
        ),
    )


def _optional(strategy):
    return st.one_of(st.none(), strategy)


def _set(message, **fields):
    """Set only the fields that were drawn (unset optional fields mean the defaults)."""
    for name, value in fields.items():
        if value is not None:
            setattr(message, name, value)
    return message


def _copy(message):
    """A copy, so changing it leaves the shared examples alone."""
    out = type(message)()
    out.CopyFrom(message)
    return out


# A field is drawn from its valid values or, when the draw picks it as hostile, from anything the
# wire allows: a request is valid, has exactly one bad field, or has bad fields at random, so the
# checks behind each field are each reached (all-random requests fail at the first field).
GOOD_CLOUDS = st.sampled_from(
    [
        pb.Cloud(points=pb.Points(xyz=BOX_POINTS.ravel().tolist())),
        pb.Cloud(f32le=BOX_POINTS.astype("<f4").tobytes(), units="m"),
        pb.Cloud(file=pb.MeshFile(data=BOX_NPY, format="npy")),
        pb.Cloud(file=pb.MeshFile(data=BOX_STL, format=".STL")),
        pb.Cloud(points=pb.Points(xyz=(BOX_POINTS * 1000).ravel().tolist()), units="mm"),
    ]
)
BAD_CLOUDS = st.one_of(
    st.builds(lambda xyz: pb.Cloud(points=pb.Points(xyz=xyz)), st.lists(doubles, max_size=400)),
    st.builds(
        lambda b: pb.Cloud(f32le=b), st.one_of(_mutated(BOX_POINTS.astype("<f4").tobytes()), st.binary(max_size=2000))
    ),
    st.builds(
        lambda data, fmt: pb.Cloud(file=pb.MeshFile(data=data, format=fmt)),
        st.one_of(_mutated(BOX_NPY), _mutated(BOX_STL), st.binary(max_size=1000)),
        st.one_of(st.sampled_from(["npy", "stl", "obj", "ply", "glb", "", "exe"]), st.text(max_size=6)),
    ),
    st.builds(
        lambda c, u: _set(_copy(c), units=u),
        GOOD_CLOUDS,
        st.one_of(st.sampled_from(["km", "M", " m"]), st.text(max_size=4)),
    ),
    st.just(pb.Cloud()),
)


@st.composite
def hostile_fields(draw, fields: tuple[str, ...]) -> set[str]:
    mode = draw(st.sampled_from(["valid", "one", "any"]))
    if mode == "valid":
        return set()
    if mode == "one":
        return {draw(st.sampled_from(fields))}
    return draw(st.sets(st.sampled_from(fields)))


def _field(draw, hostile: set[str], name: str, good, bad):
    return draw(bad if name in hostile else good)


@st.composite
def contact_maps_requests(draw):
    hostile = draw(hostile_fields(("cloud", "n_samples", "seed")))
    return _set(
        pb.ContactMapsRequest(cloud=_field(draw, hostile, "cloud", GOOD_CLOUDS, BAD_CLOUDS)),
        n_samples=_field(draw, hostile, "n_samples", _optional(st.integers(1, 2)), int32),
        seed=_field(draw, hostile, "seed", _optional(st.integers(0, 2**31 - 1)), int64),
    )


GRASP_FIELDS = ("cloud", "contact_map", "n_samples", "directions", "iterations", "seed", "finger_weights", "wait_s")


@st.composite
def grasp_requests(draw, waits: bool):
    hostile = draw(hostile_fields(GRASP_FIELDS))
    cloud = _field(draw, hostile, "cloud", GOOD_CLOUDS, BAD_CLOUDS)
    req = pb.GraspRequest(cloud=cloud)
    n = len(cloud.points.xyz) // 3 if cloud.HasField("points") else 0
    given_map = st.lists(st.integers(0, 5), min_size=n, max_size=n).filter(lambda m: any(m)) if n else st.just([])
    req.contact_map.extend(
        _field(
            draw,
            hostile,
            "contact_map",
            st.one_of(st.just([]), given_map),
            st.one_of(st.lists(st.integers(-3, 8), min_size=300, max_size=300), st.lists(int32, max_size=50)),
        )
    )
    # Unset directions and iterations mean the defaults (6, 300), beyond this service's limits.
    small = {"n_samples": (1, 1 if req.contact_map else 2), "directions": (1, 2), "iterations": (1, 40)}
    for name, (lo, hi) in small.items():
        good = st.integers(lo, hi) if name != "n_samples" else _optional(st.integers(lo, hi))
        _set(req, **{name: _field(draw, hostile, name, good, _optional(st.one_of(st.integers(lo - 2, hi + 2), int32)))})
    _set(req, seed=_field(draw, hostile, "seed", _optional(st.integers(0, 2**31 - 1)), int64))
    if "finger_weights" in hostile or draw(st.booleans()):
        weights = pb.FingerWeights()
        for finger in ("thumb", "index", "middle", "ring", "pinky"):
            _set(
                weights,
                **{finger: _field(draw, hostile, "finger_weights", _optional(st.floats(0.5, 100)), _optional(doubles))},
            )
        req.finger_weights.CopyFrom(weights)
    if draw(st.booleans()):
        req.returns.CopyFrom(
            pb.ReturnFields(
                vertices=draw(st.booleans()),
                faces=draw(st.booleans()),
                joints=draw(st.booleans()),
                trajectory=draw(st.booleans()),
            )
        )
    # SubmitGrasp must refuse wait_s (so any wait_s there is hostile); Grasp takes up to 1 s here.
    if waits:
        _set(req, wait_s=_field(draw, hostile, "wait_s", st.floats(0, 1), doubles))
    elif "wait_s" in hostile:
        req.wait_s = draw(doubles)
    return req


job_ids = st.one_of(st.text(max_size=80), st.from_regex(r"[0-9a-f]{32}", fullmatch=True), st.just(""))


# ---------------------------------------------------------------- checks


def _call(channel, method: str, request, raw: bool = False):
    """The method's answer (a list of messages for WatchJob), or the RpcError; checks the error blames
    the caller."""
    path = f"/graingrasp.v1.GraspService/{method}"
    stream = method == "WatchJob"
    kwargs = (
        {}
        if raw
        else {
            "request_serializer": type(request).SerializeToString,
            "response_deserializer": pb.Job.FromString
            if method != "ContactMaps"
            else pb.ContactMapsResponse.FromString,
        }
    )
    call = (channel.unary_stream if stream else channel.unary_unary)(path, **kwargs)
    try:
        answer = call(request, timeout=60)
        answer = list(answer) if stream else answer
    except grpc.RpcError as exc:
        code = exc.code()
        SEEN[f"{method} {code.name}"] = SEEN.get(f"{method} {code.name}", 0) + 1
        assert code in BLAMES_CALLER, f"{method}: {code.name} {exc.details()!r} for {request!r:.300}"
        assert exc.details(), f"{method}: {code.name} without details"
        if code == grpc.StatusCode.INVALID_ARGUMENT:
            trailing = dict(exc.trailing_metadata() or ())
            assert trailing.get("field"), f"{method}: INVALID_ARGUMENT without the field: {exc.details()!r}"
            key = f"{method} {trailing['field']}"
            FIELDS[key] = FIELDS.get(key, 0) + 1
        return exc
    SEEN[f"{method} OK"] = SEEN.get(f"{method} OK", 0) + 1
    return answer


def _cancel(channel, answer) -> None:
    """Jobs that were accepted are cancelled, so the queue stays short."""
    if isinstance(answer, pb.Job) and answer.id:
        SUBMITTED.append(answer.id)
        if answer.state in (pb.Job.STATE_QUEUED, pb.Job.STATE_RUNNING):
            pb_grpc.GraspServiceStub(channel).CancelJob(pb.JobRef(id=answer.id), timeout=30)


@FUZZ
@given(request=contact_maps_requests())
def _fuzz_contact_maps(channel, request):
    answer = _call(channel, "ContactMaps", request)
    if isinstance(answer, pb.ContactMapsResponse):
        n = len(answer.maps[0].labels)
        assert answer.maps and all(len(m.labels) == n and set(m.labels) <= set(range(6)) for m in answer.maps)


def test_contact_maps(channel):
    _fuzz_contact_maps(channel)


@pytest.mark.parametrize("method", ["Grasp", "SubmitGrasp"])
def test_grasp_requests(channel, method):
    @FUZZ
    @given(request=grasp_requests(waits=method == "Grasp"))
    def one(request):
        answer = _call(channel, method, request)
        if method == "SubmitGrasp" and request.HasField("wait_s"):
            assert isinstance(answer, grpc.RpcError) and answer.code() == grpc.StatusCode.INVALID_ARGUMENT
        _cancel(channel, answer)

    one()


@pytest.mark.parametrize("method", ["GetJob", "CancelJob", "WatchJob"])
def test_job_refs(channel, method):
    @FUZZ
    @given(data=st.data())
    def one(data):
        known = st.sampled_from(SUBMITTED) if SUBMITTED else job_ids
        job_id = data.draw(st.one_of(job_ids, known))
        answer = _call(channel, method, pb.JobRef(id=job_id))
        if job_id in SUBMITTED:
            assert not isinstance(answer, grpc.RpcError) or answer.code() == grpc.StatusCode.NOT_FOUND
        elif not isinstance(answer, grpc.RpcError):
            raise AssertionError(f"{method} found a job for the made-up id {job_id!r}")

    one()


@pytest.mark.parametrize("method", ["ContactMaps", "Grasp", "SubmitGrasp", "GetJob", "CancelJob", "WatchJob"])
def test_raw_bytes(channel, method):
    """Bytes that are seldom a valid message: the wire format itself is fuzzed."""
    f32le = pb.Cloud(f32le=BOX_POINTS.astype("<f4").tobytes())
    valid = {
        "ContactMaps": pb.ContactMapsRequest(cloud=f32le),
        "Grasp": pb.GraspRequest(cloud=f32le, iterations=5, directions=1, wait_s=0.5),
        "SubmitGrasp": pb.GraspRequest(cloud=f32le, iterations=5, directions=1),
    }
    valid = valid.get(method, pb.JobRef(id="0" * 32)).SerializeToString()

    @FUZZ
    @given(raw=st.one_of(_mutated(valid), st.binary(max_size=300)))
    def one(raw):
        answer = _call(channel, method, raw, raw=True)
        if method in ("Grasp", "SubmitGrasp") and isinstance(answer, bytes):
            _cancel(channel, pb.Job.FromString(answer))

    one()


def test_undecodable_bytes_name_the_message(channel):
    exc = _call(channel, "GetJob", b"\xff\xff\xff", raw=True)
    assert exc.code() == grpc.StatusCode.INVALID_ARGUMENT
    assert "graingrasp.v1.JobRef" in exc.details() and dict(exc.trailing_metadata())["field"] == "request"


def test_after_fuzzing_no_server_errors_and_no_worker_died(fuzz_service):
    # Run alone, it checks a service nothing was sent to; the counts say how much was.
    text = http_json("GET", fuzz_service.url("/metrics"))[2].decode()
    bad = [
        x
        for x in text.splitlines()
        if x.startswith("graingrasp_grpc_requests_total") and any(f'code="{c}"' in x for c in ("INTERNAL", "UNKNOWN"))
    ]
    assert not bad, bad
    assert "graingrasp_worker_restarts 0.0" in text
    assert http_json("GET", fuzz_service.url("/readyz"))[0] == 200
    print(f"fuzzed {sum(SEEN.values())} gRPC calls: {dict(sorted(SEEN.items()))}")
    print(f"INVALID_ARGUMENT by field: {dict(sorted(FIELDS.items()))}")
