"""Real service processes for the tests: `graingrasp serve` on free ports with its own job store, and
for the Celery backend a redis-server and `graingrasp worker` of the test's own."""

from __future__ import annotations

import contextlib
import json
import os
import signal
import subprocess
import time
import urllib.error
import urllib.request
from pathlib import Path

import pytest
import redis

from tests.conftest import REPO, free_port, graingrasp_cmd
from tests.system_tools import require


def http_json(method: str, url: str, body=None, headers: dict | None = None, timeout: float = 60):
    """(status, headers (case-insensitive), parsed JSON or raw bytes) without raising on 4xx/5xx."""
    data = None if body is None else (body if isinstance(body, bytes) else json.dumps(body).encode())
    h = {"Content-Type": "application/json"} if body is not None and not isinstance(body, bytes) else {}
    h.update(headers or {})
    req = urllib.request.Request(url, data=data, method=method, headers=h)
    try:
        with urllib.request.urlopen(req, timeout=timeout) as r:
            raw, status, hdrs = r.read(), r.status, r.headers
    except urllib.error.HTTPError as e:
        raw, status, hdrs = e.read(), e.code, e.headers
    try:
        return status, hdrs, json.loads(raw)
    except (json.JSONDecodeError, UnicodeDecodeError):
        return status, hdrs, raw


class ServiceProcess:
    """One `graingrasp serve` subprocess. ``store`` is its SQLite job store, kept across restarts."""

    def __init__(
        self,
        tmp: Path,
        workers: int = 1,
        grpc: bool = True,
        env: dict | None = None,
        wait_path: str = "/readyz",
        **flags,
    ):
        self.tmp = tmp
        self.store = str(tmp / "jobs.sqlite3")
        self.workers, self.grpc, self.flags = workers, grpc, flags
        #: What start() waits for: /readyz (workers up), or /healthz where none can be yet.
        self.wait_path = wait_path
        self.env = dict(os.environ, GRAINGRASP_JSON_LOGS="true", **(env or {}))
        self.proc: subprocess.Popen | None = None
        self.starts = 0

    def start(self, timeout: float = 90, keep_ports: bool = False) -> ServiceProcess:
        """keep_ports: listen where the last start did (clients reconnect to the same address)."""
        if not (keep_ports and self.starts):
            self.port = free_port()
            self.grpc_port = free_port() if self.grpc else 0
        args = [
            "serve",
            "--port",
            str(self.port),
            "--grpc-port",
            str(self.grpc_port),
            "--workers",
            str(self.workers),
            "--threads",
            "1",
            "--job-store",
            self.store,
        ]
        for k, v in self.flags.items():
            args += [f"--{k.replace('_', '-')}", str(v)]
        self.log_path = self.tmp / f"service-{self.starts}.log"
        self.starts += 1
        self._log = open(self.log_path, "wb")
        self.proc = subprocess.Popen(
            graingrasp_cmd() + args,
            cwd=REPO,
            stdout=self._log,
            stderr=subprocess.STDOUT,
            env=self.env,
            start_new_session=True,
        )
        deadline = time.time() + timeout
        while time.time() < deadline:
            if self.proc.poll() is not None:
                pytest.fail(f"service exited with {self.proc.returncode}:\n{self.log()}")
            try:
                if http_json("GET", self.url(self.wait_path), timeout=2)[0] == 200:
                    return self
            except OSError:
                pass
            time.sleep(0.2)
        self.kill()
        pytest.fail("service did not become ready:\n" + self.log())

    @property
    def base(self) -> str:
        return f"http://127.0.0.1:{self.port}"

    @property
    def grpc_target(self) -> str:
        return f"127.0.0.1:{self.grpc_port}"

    def url(self, path: str) -> str:
        return self.base + path

    def log(self) -> str:
        return self.log_path.read_text(errors="replace") if self.log_path.exists() else ""

    def worker_pids(self) -> list[int]:
        """The worker processes: children of the service process."""
        out = subprocess.run(["pgrep", "-P", str(self.proc.pid)], capture_output=True, text=True).stdout
        pids = [int(p) for p in out.split()]
        # Spawned workers run multiprocessing's spawn main; the resource tracker is not a worker.
        return [p for p in pids if "spawn_main" in Path(f"/proc/{p}/cmdline").read_bytes().decode(errors="replace")]

    def stop(self, timeout: float = 30) -> None:
        if self.proc is not None and self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
            try:
                self.proc.wait(timeout)
            except subprocess.TimeoutExpired:
                self.kill()
        self._close()

    def kill(self) -> None:
        """SIGKILL the whole process group: the service and its workers, as a crash would."""
        if self.proc is not None and self.proc.poll() is None:
            os.killpg(self.proc.pid, signal.SIGKILL)
            self.proc.wait(10)
        self._close()

    def _close(self) -> None:
        if getattr(self, "_log", None) is not None:
            self._log.close()
            self._log = None


@pytest.fixture
def start_service(tmp_path):
    """Factory: start_service(workers=1, **flags) -> a ready ServiceProcess; all stopped afterwards."""
    made: list[ServiceProcess] = []

    def start(**kw) -> ServiceProcess:
        s = ServiceProcess(tmp_path / f"svc{len(made)}", **kw)
        s.tmp.mkdir()
        made.append(s)
        return s.start()

    yield start
    for s in made:
        s.stop()


@pytest.fixture(scope="module")
def shared_service(tmp_path_factory):
    """One service (1 worker, gRPC on) for the tests of a module that don't disturb it."""
    s = ServiceProcess(tmp_path_factory.mktemp("shared"))
    s.start()
    yield s
    s.stop()


class RedisServer:
    """redis-server on a free port with an append-only file in ``tmp``: survives its restarts."""

    def __init__(self, tmp: Path):
        self.tmp, self.port = tmp, free_port()
        self.proc = None

    @property
    def url(self) -> str:
        return f"redis://127.0.0.1:{self.port}/0"

    def start(self) -> RedisServer:
        self.proc = subprocess.Popen(
            [
                "redis-server",
                "--port",
                str(self.port),
                "--bind",
                "127.0.0.1",
                "--dir",
                str(self.tmp),
                "--appendonly",
                "yes",
                "--appendfsync",
                "always",
                "--save",
                "",
            ],
            stdout=open(self.tmp / "redis.log", "ab"),
            stderr=subprocess.STDOUT,
        )
        client = redis.Redis(port=self.port)
        for _ in range(100):
            try:
                client.ping()
                return self
            except redis.ConnectionError:
                time.sleep(0.05)
        raise RuntimeError("redis-server did not start")

    def stop(self) -> None:
        if self.proc and self.proc.poll() is None:
            self.proc.terminate()
            self.proc.wait(10)

    def client(self) -> redis.Redis:
        return redis.Redis(port=self.port)


class CeleryWorker:
    """`graingrasp worker --concurrency N` in its own process group."""

    def __init__(self, tmp: Path, broker: str, concurrency: int = 2, env: dict | None = None):
        self.tmp, self.broker, self.concurrency = tmp, broker, concurrency
        self.env = dict(os.environ, GRAINGRASP_BROKER_URL=broker, **(env or {}))
        self.proc = None
        self.starts = 0

    def start(self, timeout: float = 90) -> CeleryWorker:
        log = open(self.tmp / f"worker-{self.starts}.log", "wb")
        self.starts += 1
        self.proc = subprocess.Popen(
            graingrasp_cmd() + ["worker", "--concurrency", str(self.concurrency), "--threads", "1"],
            cwd=REPO,
            stdout=log,
            stderr=subprocess.STDOUT,
            env=self.env,
            start_new_session=True,
        )
        client = redis.Redis.from_url(self.broker)
        deadline = time.time() + timeout
        while time.time() < deadline:
            if len(list(client.scan_iter(match="graingrasp:worker:*"))) >= self.concurrency:
                return self
            assert self.proc.poll() is None, (self.tmp / f"worker-{self.starts - 1}.log").read_text()
            time.sleep(0.2)
        raise RuntimeError("worker processes did not come up")

    def stop(self) -> None:
        if self.proc and self.proc.poll() is None:
            os.killpg(self.proc.pid, signal.SIGTERM)
            try:
                self.proc.wait(45)  # the soft shutdown gives running jobs 20 s
            except subprocess.TimeoutExpired:
                os.killpg(self.proc.pid, signal.SIGKILL)
                self.proc.wait(5)
        # Their heartbeats expire on their own; drop them so the next start counts afresh.
        client = redis.Redis.from_url(self.broker)
        for k in client.scan_iter(match="graingrasp:worker:*"):
            client.delete(k)

    def log(self) -> str:
        return "".join(p.read_text(errors="replace") for p in sorted(self.tmp.glob("worker-*.log")))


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
