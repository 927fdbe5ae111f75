"""Real service processes for the tests: `graingrasp serve` on free ports with its own job store."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import time
import urllib.error
import urllib.request
from pathlib import Path

import pytest

from tests.conftest import REPO, free_port, graingrasp_cmd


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

    def __init__(self, tmp: Path, workers: int = 1, grpc: bool = True, env: dict | None = None,
                 wait_path: str = "/readyz", **flags):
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
        args = ["serve", "--port", str(self.port), "--grpc-port", str(self.grpc_port), "--workers",
                str(self.workers), "--threads", "1", "--job-store", self.store]  # fmt: skip
        for k, v in self.flags.items():
            args += [f"--{k.replace('_', '-')}", str(v)]
        self.log_path = self.tmp / f"service-{self.starts}.log"
        self.starts += 1
        self._log = open(self.log_path, "wb")
        self.proc = subprocess.Popen(graingrasp_cmd() + args, cwd=REPO, stdout=self._log, stderr=subprocess.STDOUT,
                                     env=self.env, start_new_session=True)  # fmt: skip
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
