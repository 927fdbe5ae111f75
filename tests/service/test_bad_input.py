"""Every kind of bad input gets a 4xx problem+json naming the field, never a 5xx, never a dead
worker, never a lost job (against one real server that all the cases share)."""

from __future__ import annotations

import base64
import io
import json
import re

import numpy as np
import pytest

from tests.harness import ServiceProcess, http_json
from tests.service.test_api import multipart, npy_bytes

MAX_POINTS = 2000
MAX_BODY = 1_000_000


@pytest.fixture(scope="module")
def svc(tmp_path_factory):
    with ServiceProcess(
        tmp_path_factory.mktemp("bad"),
        grpc=False,
        env={
            "GRAINGRASP_MAX_POINTS": str(MAX_POINTS),
            "GRAINGRASP_MAX_BODY_BYTES": str(MAX_BODY),
            "GRAINGRASP_MAX_ITERATIONS": "500",
        },
    ) as s:
        yield s


@pytest.fixture(scope="module")
def cloud(box_cloud):
    return box_cloud.tolist()


def _labels_without(finger: int, n: int = 500) -> list[int]:
    lab = [(i % 6) for i in range(n)]
    return [0 if x == finger else x for x in lab]


def _resized(cloud: list, across_m: float) -> list:
    c = np.asarray(cloud)
    return ((c - c.mean(0)) * (across_m / np.ptp(c, axis=0).max())).tolist()


class _Evil:
    def __reduce__(self):
        return (print, ("pickled payload ran",))


def _pickled_npy() -> bytes:
    buf = io.BytesIO()
    np.save(buf, np.array([_Evil()], dtype=object), allow_pickle=True)
    return buf.getvalue()


# (case id, route, JSON body builder (cloud -> body), expected status, expected field)
JSON_CASES = [
    ("points-wrong-shape", "/grasp", lambda c: {"points": [[1.0, 2.0]] * 100}, 422, "points[0][2]"),
    ("points-not-numbers", "/grasp", lambda c: {"points": [["a", "b", "c"]] * 100}, 422, "points[0][0]"),
    ("too-few-points", "/grasp", lambda c: {"points": c[:10]}, 422, "points"),
    ("too-many-points", "/contact_maps", lambda c: {"points": (c * 5)[: MAX_POINTS + 1]}, 422, "points"),
    ("degenerate-cloud", "/grasp", lambda c: {"points": [[0.0, 0.0, 0.0]] * 100}, 422, "points"),
    ("no-cloud", "/grasp", lambda c: {"iterations": 10}, 422, "body"),
    ("two-clouds", "/grasp", lambda c: {"points": c, "points_b64": "AAAA"}, 422, "body"),
    ("b64-not-base64", "/grasp", lambda c: {"points_b64": "***"}, 422, "points_b64"),
    ("b64-wrong-length", "/grasp", lambda c: {"points_b64": base64.b64encode(b"x" * 13).decode()}, 422, "points_b64"),
    ("unknown-field", "/grasp", lambda c: {"points": c, "colour": "red"}, 422, "colour"),
    (
        "unknown-nested-field",
        "/grasp",
        lambda c: {"points": c, "finger_weights": {"toe": 1}},
        422,
        "finger_weights.toe",
    ),
    (
        "finger-weights-all-zero",
        "/grasp",
        lambda c: {"points": c, "finger_weights": {f: 0 for f in ("thumb", "index", "middle", "ring", "pinky")}},
        422,
        "finger_weights",
    ),
    (
        "finger-weight-negative",
        "/grasp",
        lambda c: {"points": c, "finger_weights": {"thumb": -1}},
        422,
        "finger_weights.thumb",
    ),
    ("contact-map-wrong-length", "/grasp", lambda c: {"points": c, "contact_map": [1, 2, 3]}, 422, "contact_map"),
    ("contact-map-bad-label", "/grasp", lambda c: {"points": c, "contact_map": [7] * len(c)}, 422, "contact_map"),
    # Found by the fuzzer: JSON integers beyond int64 were a 500 (OverflowError).
    (
        "contact-map-huge-integer",
        "/grasp",
        lambda c: {"points": c, "contact_map": [10**30] * len(c)},
        422,
        "contact_map",
    ),
    (
        "contact-map-missing-finger",
        "/grasp",
        lambda c: {"points": c, "contact_map": _labels_without(5, len(c))},
        422,
        "contact_map",
    ),
    (
        "contact-map-with-samples",
        "/grasp",
        lambda c: {"points": c, "contact_map": _labels_without(-1, len(c)), "n_samples": 2},
        422,
        "n_samples",
    ),
    ("iterations-over-service-limit", "/grasp", lambda c: {"points": c, "iterations": 501}, 422, "iterations"),
    ("directions-zero", "/grasp", lambda c: {"points": c, "directions": 0}, 422, "directions"),
    ("samples-over-limit", "/contact_maps", lambda c: {"points": c, "n_samples": 17}, 422, "n_samples"),
    ("bad-units", "/grasp", lambda c: {"points": c, "units": "inch"}, 422, "units"),
    ("object-too-small", "/grasp", lambda c: {"points": _resized(c, 0.003)}, 422, "points"),
    ("object-too-small-maps", "/contact_maps", lambda c: {"points": _resized(c, 0.003)}, 422, "points"),
    (
        "plane-normal-zero",
        "/grasp",
        lambda c: {"points": c, "support_plane": {"normal": [0, 0, 0], "point": [0, 0, 0]}},
        422,
        "support_plane.normal",
    ),
    (
        "plane-above-the-object",
        "/grasp",
        lambda c: {"points": c, "support_plane": {"normal": [0, 0, 1], "point": [0, 0, 1.0]}},
        422,
        "support_plane.normal",
    ),
    (
        "plane-point-short",
        "/grasp",
        lambda c: {"points": c, "support_plane": {"normal": [0, 0, 1], "point": [0, 0]}},
        422,
        "support_plane.point[2]",
    ),
    ("camera-two-numbers", "/grasp", lambda c: {"points": c, "camera": [0.0, 1.0]}, 422, "camera[2]"),
    ("camera-inside-the-object", "/grasp", lambda c: {"points": c, "camera": np.mean(c, 0).tolist()}, 422, "camera"),
    ("camera-inside-maps", "/contact_maps", lambda c: {"points": c, "camera": np.mean(c, 0).tolist()}, 422, "camera"),
    (
        "region-empty-box",
        "/grasp",
        lambda c: {"points": c, "contact_region": {"box": {"min": [0, 0, 0], "max": [0.1, 0.1, 0]}}},
        422,
        "contact_region.box",
    ),
    (
        "region-outside-the-object",
        "/grasp",
        lambda c: {"points": c, "contact_region": {"sphere": {"center": [1, 1, 1], "radius": 0.01}}},
        422,
        "contact_region",
    ),
    (
        "region-outside-maps",
        "/contact_maps",
        lambda c: {"points": c, "contact_region": {"sphere": {"center": [1, 1, 1], "radius": 0.01}}},
        422,
        "contact_region",
    ),
    (
        "region-radius-zero",
        "/grasp",
        lambda c: {"points": c, "avoid_region": {"sphere": {"center": [0, 0, 0], "radius": 0}}},
        422,
        "avoid_region.sphere.radius",
    ),
    (
        "region-two-forms",
        "/grasp",
        lambda c: {
            "points": c,
            "contact_region": {"mask": [True] * len(c), "sphere": {"center": [0, 0, 0], "radius": 1}},
        },
        422,
        "contact_region",
    ),
    ("region-no-form", "/grasp", lambda c: {"points": c, "avoid_region": {}}, 422, "avoid_region"),
    (
        "region-mask-wrong-length",
        "/grasp",
        lambda c: {"points": c, "contact_region": {"mask": [True] * 10}},
        422,
        "contact_region.mask",
    ),
    (
        "avoid-region-everything",
        "/grasp",
        lambda c: {"points": c, "avoid_region": {"box": {"min": [-1, -1, -1], "max": [1, 1, 1]}}},
        422,
        "avoid_region",
    ),
    ("evaluate-without-a-mesh", "/grasp", lambda c: {"points": c, "evaluate": True}, 422, "evaluate"),
    (
        "contact-region-inside-the-avoid-region",
        "/grasp",
        lambda c: {
            "points": c,
            "contact_region": {"box": {"min": [-1, -1, 0.0], "max": [1, 1, 1]}},
            "avoid_region": {"box": {"min": [-1, -1, -0.005], "max": [1, 1, 1]}},
        },
        422,
        "contact_region",
    ),
    ("hand-unknown", "/grasp", lambda c: {"points": c, "hand": "middle"}, 422, "hand"),
    ("hand-unknown-maps", "/contact_maps", lambda c: {"points": c, "hand": "both"}, 422, "hand"),
    ("n-grasps-zero", "/grasp", lambda c: {"points": c, "n_grasps": 0}, 422, "n_grasps"),
    ("n-grasps-over", "/grasp", lambda c: {"points": c, "n_grasps": 17}, 422, "n_grasps"),
    (
        "bad-return-flag",
        "/grasp",
        lambda c: {"points": c, "return": {"vertices": "yes please"}},
        422,
        "return.vertices",
    ),
]


@pytest.mark.parametrize("route,build,status,field", [c[1:] for c in JSON_CASES], ids=[c[0] for c in JSON_CASES])
def test_bad_json_bodies(svc, cloud, route, build, status, field):
    st, h, p = http_json("POST", svc.url(route), build(cloud))
    assert st == status, p
    assert h["Content-Type"] == "application/problem+json"
    assert p["status"] == st and p["field"] == field and p["detail"] and p["instance"] == route


RAW_CASES = [
    ("malformed-json", b'{"points": [[1, 2', "application/json", 422, "body"),
    ("not-an-object", b"[1, 2, 3]", "application/json", 422, "body"),
    ("empty-body", b"", "application/json", 422, "body"),
    ("nan-literal", None, "application/json", 422, "points[0][0]"),
    ("inf-literal", None, "application/json", 422, "points[0][1]"),
    ("not-utf8", b"\xff\xfe{", "application/json", 422, "body"),
    ("unsupported-content-type", b"x,y,z", "text/csv", 415, "content-type"),
]


@pytest.mark.parametrize("body,ctype,status,field", [c[1:] for c in RAW_CASES], ids=[c[0] for c in RAW_CASES])
def test_bad_raw_bodies(svc, cloud, body, ctype, status, field):
    if body is None:
        # JSON has no NaN or Infinity, but Python's parser takes them: they must still be refused.
        first = "[NaN, 0, 0]" if field == "points[0][0]" else "[0, Infinity, 0]"
        body = ('{"points": [' + first + ", " + json.dumps(cloud)[1:] + "}").encode()
    st, h, p = http_json("POST", svc.url("/grasp"), body, {"Content-Type": ctype})
    assert st == status, p
    assert h["Content-Type"] == "application/problem+json" and p["field"] == field


#: A valid 200-point cloud as an upload, for the cases whose fault is elsewhere.
CLOUD_FILE = {"file": ("c.npy", npy_bytes(np.random.default_rng(0).normal(size=(200, 3))))}
UPLOAD_CASES = [
    ("corrupt-stl", {"file": ("box.stl", b"solid nothing here")}, {}, "file"),
    ("corrupt-glb", {"file": ("box.glb", b"glTF\x02\x00\x00\x00garbage")}, {}, "file"),
    ("corrupt-ply", {"file": ("box.ply", b"ply\nformat ascii 1.0\nelement vertex 9\nend_header\n1 2\n")}, {}, "file"),
    ("unknown-suffix", {"file": ("cloud.xyz", b"0 0 0\n")}, {}, "file"),
    ("no-file", {}, {"units": "mm"}, "file"),
    ("npy-object-dtype", {"file": ("c.npy", _pickled_npy())}, {}, "file"),
    ("npy-wrong-shape", {"file": ("c.npy", npy_bytes(np.zeros((100, 2))))}, {}, "file"),
    ("npy-truncated", {"file": ("c.npy", npy_bytes(np.zeros((100, 3)))[:90])}, {}, "file"),
    ("npy-huge-header", {"file": ("c.npy", b"\x93NUMPY\x01\x00\xff\xff" + b" " * 200)}, {}, "file"),
    ("npy-text-dtype", {"file": ("c.npy", npy_bytes(np.array([["a", "b", "c"]] * 100)))}, {}, "file"),
    ("bad-options-json", CLOUD_FILE, {"options": "{not json"}, "options"),
    ("unknown-form-field", CLOUD_FILE, {"colour": "red"}, "colour"),
    ("cloud-in-options", CLOUD_FILE, {"points_b64": "AAAA"}, "points_b64"),
    ("contact-map-text", CLOUD_FILE, {"contact_map": "one two"}, "contact_map"),
]


@pytest.mark.parametrize("files,fields,field", [c[1:] for c in UPLOAD_CASES], ids=[c[0] for c in UPLOAD_CASES])
def test_bad_uploads(svc, files, fields, field):
    body, headers = multipart(fields, files)
    st, h, p = http_json("POST", svc.url("/grasp"), body, headers)
    assert st == 422, p
    assert h["Content-Type"] == "application/problem+json" and p["field"] == field
    assert "pickled payload ran" not in svc.log()


def test_too_large_bodies(svc, cloud):
    big = json.dumps({"points": cloud * 60}).encode()  # about 1.4 MB, over the 1 MB limit
    assert len(big) > MAX_BODY
    st, h, p = http_json("POST", svc.url("/grasp"), big)
    assert st == 413 and p["type"] == "/problems/payload-too-large" and str(MAX_BODY) in p["detail"]
    body, headers = multipart({}, {"file": ("big.npy", b"\x00" * (MAX_BODY + 10))})
    assert http_json("POST", svc.url("/grasp"), body, headers)[0] == 413


def test_unknown_jobs_routes_and_params(svc, cloud):
    st, h, p = http_json("GET", svc.url("/jobs/0000000000000000"))
    assert st == 404 and p["type"] == "/problems/job-not-found"
    assert http_json("GET", svc.url("/jobs/0000000000000000/hand.obj"))[0] == 404
    assert http_json("GET", svc.url("/jobs/0000000000000000/hand.stp"))[2]["field"] == "fmt"
    st, _, p = http_json("GET", svc.url("/no/such/route"))
    assert st == 404 and p["type"] == "/problems/not-found"
    st, _, p = http_json("POST", svc.url("/grasp?wait=-1"), {"points": cloud})
    assert st == 422 and p["field"] == "wait"
    st, _, p = http_json("POST", svc.url("/grasp?wait=100000"), {"points": cloud})
    assert st == 422 and p["field"] == "wait"
    st, _, p = http_json("DELETE", svc.url("/healthz"))
    assert st == 405


def test_a_failed_job_has_no_hand_and_the_service_is_unharmed(svc, cloud):
    # All finger weights but pinky's are zero and the CVAE rarely gives the pinky points: the
    # job is accepted (the map is not known yet) and may fail in the worker with a clear reason.
    st, _, j = http_json(
        "POST",
        svc.url("/grasp?wait=60"),
        {
            "points": cloud,
            "iterations": 20,
            "directions": 1,
            "finger_weights": {"thumb": 0, "index": 0, "middle": 0, "ring": 0, "pinky": 1},
        },
    )
    assert st == 200 and j["state"] in ("succeeded", "failed")
    if j["state"] == "failed":
        assert j["error"]["type"] == "InputError" and "touched no finger" in j["error"]["detail"]
        st, _, p = http_json("GET", svc.url(f"/jobs/{j['id']}/hand.obj"))
        assert st == 409 and p["type"] == "/problems/job-not-done"
    # After every bad request above: no worker died, nothing answered 5xx, and work still runs.
    text = http_json("GET", svc.url("/metrics"))[2].decode()
    assert "graingrasp_worker_restarts 0.0" in text
    assert not [x for x in text.splitlines() if x.startswith("graingrasp_http_requests_total") and 'status="5' in x]
    st, _, j = http_json("POST", svc.url("/grasp?wait=60"), {"points": cloud, "iterations": 20, "directions": 1})
    assert st == 200 and j["state"] == "succeeded"


def _read_response(sock) -> str:
    """One whole HTTP response: the head and a body may arrive in separate segments."""
    data = b""
    while b"\r\n\r\n" not in data:
        chunk = sock.recv(4096)
        if not chunk:
            break
        data += chunk
    head, _, body = data.partition(b"\r\n\r\n")
    m = re.search(rb"(?im)^content-length:\s*(\d+)", head)
    while m and len(body) < int(m.group(1)):
        chunk = sock.recv(4096)
        if not chunk:
            break
        body += chunk
    return (head + b"\r\n\r\n" + body).decode()


def test_slow_client_gets_408_and_cors_is_closed(start_service):
    import socket

    s = start_service(grpc=False, env={"GRAINGRASP_BODY_TIMEOUT_S": "1"})
    with socket.create_connection(("127.0.0.1", s.port), timeout=10) as sock:
        sock.sendall(
            b"POST /grasp HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\n"
            b'Content-Length: 1000\r\n\r\n{"points": ['
        )
        reply = _read_response(sock)  # the rest of the body never comes
    assert reply.startswith("HTTP/1.1 408") and "/problems/request-timeout" in reply
    st, h, _ = http_json(
        "OPTIONS",
        s.url("/grasp"),
        headers={"Origin": "https://elsewhere.example", "Access-Control-Request-Method": "POST"},
    )
    assert "access-control-allow-origin" not in {k.lower() for k in h.keys()}
    s2 = start_service(grpc=False, env={"GRAINGRASP_CORS_ORIGINS": "https://lab.example"})
    st, h, _ = http_json(
        "OPTIONS", s2.url("/grasp"), headers={"Origin": "https://lab.example", "Access-Control-Request-Method": "POST"}
    )
    assert st == 200 and h["Access-Control-Allow-Origin"] == "https://lab.example"
