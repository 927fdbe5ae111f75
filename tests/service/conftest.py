"""Real service processes for the tests (:mod:`tests.harness`, shared with the benchmarks):
`graingrasp serve` on free ports with its own job store, and for the Celery backend a redis-server
and `graingrasp worker` of the test's own."""

from __future__ import annotations

import contextlib
from pathlib import Path

import pytest

from tests.harness import CeleryWorker, RedisServer, ServiceProcess
from tests.system_tools import require


@pytest.fixture
def start_service(tmp_path):
    """Factory: start_service(workers=1, **flags) -> a ready ServiceProcess; all stopped afterwards."""
    made: list[ServiceProcess] = []

    def start(**kw) -> ServiceProcess:
        s = ServiceProcess(tmp_path / f"svc{len(made)}", **kw)
        made.append(s)
        return s.start()

    yield start
    for s in made:
        s.stop()


@pytest.fixture(scope="module")
def shared_service(tmp_path_factory):
    """One service (1 worker, gRPC on) for the tests of a module that don't disturb it."""
    with ServiceProcess(tmp_path_factory.mktemp("shared")) as s:
        yield s


@contextlib.contextmanager
def service_on(backend: str, tmp: Path, env: dict, grpc: bool = True):
    """A started ServiceProcess whose jobs run on ``backend``: "local" (its own pool) or "celery" (a
    one-process worker over a redis-server of its own; skips where redis-server is missing)."""
    env = dict(env)
    with contextlib.ExitStack() as stack:
        if backend == "celery":
            require("redis-server", package="redis-server")
            broker = RedisServer(tmp).start()
            stack.callback(broker.stop)
            stack.callback(CeleryWorker(tmp, broker.url, concurrency=1).start().stop)
            env["GRAINGRASP_BROKER_URL"] = broker.url
        s = ServiceProcess(tmp, grpc=grpc, env=env)
        s.start()
        stack.callback(s.stop)
        yield s
