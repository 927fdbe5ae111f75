"""Property-based fuzzing of the HTTP API from its own OpenAPI schema (schemathesis): generated
requests for every operation, JSON and multipart, valid and invalid. No answer may be a 5xx, every
error must be problem+json, and no worker may die.

Each runs against the local pool and the Celery backend. GRAINGRASP_FUZZ_EXAMPLES sets the examples
per operation (CI: 25; a long run: thousands in all).
"""

from __future__ import annotations

import os

import pytest
import schemathesis
from hypothesis import HealthCheck, given, settings
from hypothesis.errors import Unsatisfiable
from schemathesis import GenerationMode

from tests.harness import SMALL_LIMITS, http_json
from tests.service.conftest import service_on

EXAMPLES = int(os.environ.get("GRAINGRASP_FUZZ_EXAMPLES", "25"))
SEEN: dict[int, int] = {}


@pytest.fixture(scope="module", params=["local", "celery"])
def fuzz_service(request, tmp_path_factory):
    """The service on the local pool, then on a Celery worker over a Redis of its own."""
    with service_on(request.param, tmp_path_factory.mktemp(f"fuzz_{request.param}"), SMALL_LIMITS, grpc=False) as s:
        yield s


def _operations():
    from service.app import create_app

    # The schema the service serves (the app builds it without starting anything).
    raw = create_app().openapi()
    return [r.ok() for r in schemathesis.openapi.from_dict(raw).get_all_operations()]


OPERATIONS = _operations()


@pytest.mark.parametrize("mode", [GenerationMode.POSITIVE, GenerationMode.NEGATIVE], ids=["valid", "invalid"])
@pytest.mark.parametrize("op", OPERATIONS, ids=[f"{o.method.upper()} {o.path}" for o in OPERATIONS])
def test_no_server_errors(fuzz_service, op, mode):
    @settings(
        max_examples=EXAMPLES, deadline=None, suppress_health_check=list(HealthCheck), derandomize=True, database=None
    )
    @given(case=op.as_strategy(generation_mode=mode))
    def one(case):
        r = case.call(base_url=fuzz_service.base, timeout=60)
        SEEN[r.status_code] = SEEN.get(r.status_code, 0) + 1
        assert r.status_code < 500, f"{case.method} {case.formatted_path}: {r.status_code} {r.text[:300]}"
        if r.status_code >= 400 and r.status_code != 405:
            ctype = r.headers.get("content-type", [""])
            ctype = ctype[0] if isinstance(ctype, list) else ctype
            assert ctype.startswith("application/problem+json"), (case.formatted_path, r.headers)
            body = r.json()
            assert body["status"] == r.status_code and body["detail"]

    try:
        one()
    except Unsatisfiable:
        # An operation without parameters or body has no invalid form.
        pytest.skip(f"{op.method.upper()} {op.path} has nothing to make invalid")


def test_after_fuzzing_no_5xx_and_no_worker_died(fuzz_service):
    assert sum(SEEN.values()) > 0
    text = http_json("GET", fuzz_service.url("/metrics"))[2].decode()
    fives = [x for x in text.splitlines() if x.startswith("graingrasp_http_requests_total") and 'status="5' in x]
    assert not fives, fives
    assert "graingrasp_worker_restarts 0.0" in text
    assert http_json("GET", fuzz_service.url("/readyz"))[0] == 200
    print(f"fuzzed {sum(SEEN.values())} requests: {dict(sorted(SEEN.items()))}")
