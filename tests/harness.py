"""Real service processes on this machine, for the tests and the benchmarks alike: free ports, a
``graingrasp serve`` subprocess, a redis-server of its own, and ``graingrasp worker`` Celery
processes. Nothing here is mocked; each class starts the real program and waits until it answers.

A process that does not come up raises :class:`HarnessError` with the end of its log.
"""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import time
import urllib.error
import urllib.request
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
#: Celery workers announce themselves under these Redis keys (service.jobs.celery.records).
WORKER_KEYS = "graingrasp:worker:*"


class HarnessError(RuntimeError):
    """A process of the harness did not start or stop as it should."""


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def graingrasp_cmd() -> list[str]:
    """The installed console script when present (it proves the entry point), else the module."""
    script = Path(sys.executable).parent / "graingrasp"
    return [str(script)] if script.exists() else [sys.executable, "-m", "service.cli.main"]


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


def _tail(path: Path, chars: int = 4000) -> str:
    return path.read_text(errors="replace")[-chars:] if path.exists() else ""


def celery_worker_pids(broker_url: str) -> list[int]:
    """The Celery worker processes on this host, found by their heartbeats in Redis."""
    import redis

    host = socket.gethostname()
    try:
        keys = list(redis.Redis.from_url(broker_url).scan_iter(match=WORKER_KEYS))
    except redis.RedisError:
        return []
    pids = []
    for k in keys:
        h, _, pid = k.decode().removeprefix(WORKER_KEYS[:-1]).rpartition(":")
        if h == host and pid.isdigit() and Path(f"/proc/{pid}").exists():
            pids.append(int(pid))
    return pids


#: Service limits small enough that generated jobs stay short and no ?wait= or Grasp call holds a
#: request for long (the fuzz tests' services).
SMALL_LIMITS = {
    "GRAINGRASP_MAX_WAIT_S": "1",
    "GRAINGRASP_MAX_ITERATIONS": "40",
    "GRAINGRASP_MAX_DIRECTIONS": "2",
    "GRAINGRASP_MAX_SAMPLES": "2",
    "GRAINGRASP_QUEUE_DEPTH": "4",
    "GRAINGRASP_MAX_POINTS": "4000",
    "GRAINGRASP_MAX_BODY_BYTES": "2000000",
}


class ServiceProcess:
    """One ``graingrasp serve`` subprocess in ``tmp``: its SQLite job store (kept across restarts)
    and its logs. ``flags`` become command-line options (``queue_depth=4`` -> ``--queue-depth 4``);
    ``env`` adds settings (``GRAINGRASP_BROKER_URL`` puts it on the Celery backend)."""

    def __init__(
        self,
        tmp: Path,
        workers: int = 1,
        grpc: bool = True,
        env: dict | None = None,
        wait_path: str = "/readyz",
        **flags,
    ):
        self.tmp = Path(tmp)
        self.store = str(self.tmp / "jobs.sqlite3")
        self.workers, self.grpc, self.flags = workers, grpc, flags
        #: What start() waits for: /readyz (workers up), or /healthz where none can be yet.
        self.wait_path = wait_path
        self.env = dict(os.environ, GRAINGRASP_JSON_LOGS="true", **(env or {}))
        self.proc: subprocess.Popen | None = None
        self.starts = 0
        self.log_path = self.tmp / "service-0.log"

    def start(self, timeout: float = 120, keep_ports: bool = False) -> ServiceProcess:
        """keep_ports: listen where the last start did (clients reconnect to the same address)."""
        if not (keep_ports and self.starts):
            self.port = free_port()
            self.grpc_port = free_port() if self.grpc else 0
        args = ["serve", "--port", str(self.port), "--grpc-port", str(self.grpc_port)]
        args += ["--workers", str(self.workers), "--threads", "1", "--job-store", self.store]
        for k, v in self.flags.items():
            args += [f"--{k.replace('_', '-')}", str(v)]
        self.tmp.mkdir(parents=True, exist_ok=True)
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
                raise HarnessError(f"the service exited with {self.proc.returncode}:\n{self.log()}")
            try:
                if http_json("GET", self.url(self.wait_path), timeout=2)[0] == 200:
                    return self
            except OSError:
                pass
            time.sleep(0.2)
        self.kill()
        raise HarnessError("the service did not become ready:\n" + self.log())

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
        """The processes that run its jobs: its spawned children, or on Celery the broker's
        workers on this host."""
        broker = self.env.get("GRAINGRASP_BROKER_URL")
        if broker:
            return celery_worker_pids(broker)
        out = subprocess.run(["pgrep", "-P", str(self.proc.pid)], capture_output=True, text=True).stdout
        pids = []
        for p in out.split():
            # Spawned workers run multiprocessing's spawn main; the resource tracker is not a worker.
            try:
                if b"spawn_main" in Path(f"/proc/{p}/cmdline").read_bytes():
                    pids.append(int(p))
            except OSError:  # it ended between pgrep and the read
                pass
        return pids

    def __enter__(self) -> ServiceProcess:
        return self.start()

    def __exit__(self, *exc) -> None:
        self.stop()

    def stop(self, timeout: float = 60) -> None:
        """SIGTERM and wait (its workers finish or hand back their jobs); SIGKILL after ``timeout``."""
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


class RedisServer:
    """redis-server on a free port with an append-only file in ``tmp``, so its data survive a
    restart (:meth:`restart` keeps the port: an outage as clients see one)."""

    def __init__(self, tmp: Path):
        self.tmp, self.port = Path(tmp), free_port()
        self.proc: subprocess.Popen | None = None

    @property
    def url(self) -> str:
        return f"redis://127.0.0.1:{self.port}/0"

    def start(self, timeout: float = 5.0) -> RedisServer:
        self.tmp.mkdir(parents=True, exist_ok=True)
        args = ["--port", str(self.port), "--bind", "127.0.0.1", "--dir", str(self.tmp)]
        args += ["--appendonly", "yes", "--appendfsync", "always", "--save", ""]
        with open(self.tmp / "redis.log", "ab") as log:
            self.proc = subprocess.Popen(["redis-server", *args], stdout=log, stderr=subprocess.STDOUT)
        client = self.client()
        deadline = time.time() + timeout
        while time.time() < deadline:
            try:
                client.ping()
                return self
            except Exception:  # redis.ConnectionError, before it listens
                if self.proc.poll() is not None:
                    break
                time.sleep(0.05)
        raise HarnessError("redis-server did not start:\n" + _tail(self.tmp / "redis.log"))

    def stop(self) -> None:
        if self.proc and self.proc.poll() is None:
            self.proc.terminate()
            self.proc.wait(10)

    def restart(self, outage_s: float = 0.0) -> RedisServer:
        self.stop()
        time.sleep(outage_s)
        return self.start()

    def client(self):
        import redis

        return redis.Redis(port=self.port)


class CeleryWorker:
    """``graingrasp worker --concurrency N`` in its own process group; ready once all N processes
    have sent a heartbeat."""

    def __init__(self, tmp: Path, broker: str, concurrency: int = 2, env: dict | None = None):
        self.tmp, self.broker, self.concurrency = Path(tmp), broker, concurrency
        self.env = dict(os.environ, GRAINGRASP_BROKER_URL=broker, **(env or {}))
        self.proc: subprocess.Popen | None = None
        self.starts = 0

    def start(self, timeout: float = 120) -> CeleryWorker:
        import redis

        self.tmp.mkdir(parents=True, exist_ok=True)
        log_path = self.tmp / f"worker-{self.starts}.log"
        self.starts += 1
        with open(log_path, "wb") as log:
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
            if len(list(client.scan_iter(match=WORKER_KEYS))) >= self.concurrency:
                return self
            if self.proc.poll() is not None:
                raise HarnessError(f"the worker exited with {self.proc.returncode}:\n{_tail(log_path)}")
            time.sleep(0.2)
        raise HarnessError("the worker processes did not come up:\n" + _tail(log_path))

    def stop(self) -> None:
        import redis

        if self.proc and self.proc.poll() is None:
            os.killpg(self.proc.pid, signal.SIGTERM)
            try:
                self.proc.wait(45)  # the soft shutdown gives running jobs 20 s
            except subprocess.TimeoutExpired:
                os.killpg(self.proc.pid, signal.SIGKILL)
                self.proc.wait(5)
        # Their heartbeats expire on their own; drop them so the next start counts afresh.
        client = redis.Redis.from_url(self.broker)
        for k in client.scan_iter(match=WORKER_KEYS):
            client.delete(k)

    def pids(self) -> list[int]:
        return celery_worker_pids(self.broker)

    def log(self) -> str:
        return "".join(p.read_text(errors="replace") for p in sorted(self.tmp.glob("worker-*.log")))
