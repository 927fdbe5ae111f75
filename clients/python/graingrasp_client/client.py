"""GraspClient and AsyncGraspClient: the service's HTTP API as Python calls.

Both share the request building, the retry policy and the answer parsing below; they differ only
in how they wait. Retries: 429 and 503 answers (no job was created) and connections that could not
be opened, with exponential backoff and the server's Retry-After when it gives one.
"""

from __future__ import annotations

import asyncio
import random
import time
from collections.abc import Callable
from dataclasses import dataclass

import httpx

from .errors import GraspTimeout, JobCancelled, JobFailed, problem_error
from .inputs import options_body, request_parts
from .results import ContactMaps, GraspResult, Job

#: progress(fraction 0..1, job) while a job runs.
Progress = Callable[[float, Job], None]
#: Longest single ?wait= the client asks for: the server caps it, and a proxy might cut longer ones.
LONG_POLL_S = 20.0
RETRY_STATUSES = (429, 503)


@dataclass
class RetryPolicy:
    """attempts: tries in all; backoff_s: the first pause, doubled each time up to max_backoff_s
    (with jitter); a Retry-After header wins when it is longer."""

    attempts: int = 5
    backoff_s: float = 0.5
    max_backoff_s: float = 30.0

    def pause(self, attempt: int, retry_after: float | None) -> float:
        base = min(self.max_backoff_s, self.backoff_s * 2**attempt) * (0.5 + random.random() / 2)
        return min(self.max_backoff_s, max(base, retry_after or 0.0))


def _retry_after(r: httpx.Response) -> float | None:
    try:
        return float(r.headers["retry-after"])
    except (KeyError, ValueError):
        return None


def _check(r: httpx.Response):
    if r.status_code >= 400:
        try:
            body = r.json()
        except ValueError:
            body = r.text
        raise problem_error(r.status_code, body, _retry_after(r))
    return r


def _finished(job: Job) -> GraspResult:
    if job.state == "failed":
        raise JobFailed(job)
    if job.state == "cancelled":
        raise JobCancelled(job)
    return GraspResult.from_json(job.id, job.raw["result"])


class _Base:
    """What the two clients share: when to retry, and how a wait for a job is split into polls."""

    def __init__(self, url: str, api_key: str | None, timeout: float, retry: RetryPolicy | None):
        self.url = url.rstrip("/")
        self.retry = retry or RetryPolicy()
        self._headers = {"X-API-Key": api_key} if api_key else {}
        self._timeout = timeout

    def _retry_pause(self, attempt: int, status: int | None, retry_after: float | None = None) -> float | None:
        """The pause before the next try, or None when this answer stands. ``status`` is the HTTP
        status (or its gRPC equivalent); None: the connection could not be opened (the last attempt
        re-raises that)."""
        if attempt == self.retry.attempts - 1:
            return None
        if status is None:
            return self.retry.pause(attempt, None)
        if status in RETRY_STATUSES:
            return self.retry.pause(attempt, retry_after)
        return None

    @staticmethod
    def _deadline(timeout: float | None) -> float | None:
        return None if timeout is None else time.monotonic() + timeout

    def _poll(self, deadline: float | None, progress: Progress | None) -> tuple[float, float]:
        """(seconds left, ?wait= for the next GET): a long poll, or none when reporting progress."""
        left = LONG_POLL_S if deadline is None else max(0.0, deadline - time.monotonic())
        return left, 0.0 if progress is not None else min(LONG_POLL_S, left)

    @staticmethod
    def _polled(
        job: Job, job_id: str, deadline: float | None, timeout: float | None, progress: Progress | None
    ) -> GraspResult | None:
        """The result once the job ended (or its error raised), else None to poll again."""
        if progress is not None and job.progress is not None:
            progress(job.progress, job)
        if job.done:
            return _finished(job)
        if deadline is not None and time.monotonic() >= deadline:
            raise GraspTimeout(job_id, timeout)
        return None


def _transport_kind(transport) -> str:
    if transport in ("http", "grpc"):
        return transport
    if transport is None or isinstance(transport, (httpx.BaseTransport, httpx.AsyncBaseTransport)):
        return "http"
    raise ValueError(f"transport must be 'http', 'grpc' or an httpx transport, got {transport!r}")


def _grpc_class(cls: type, base: type, grpc_class: type) -> type:
    """The class to make for transport="grpc": the gRPC client, or ``cls`` when it already is one."""
    if issubclass(cls, grpc_class):
        return cls
    if cls is base:
        return grpc_class
    raise TypeError(
        f"{cls.__name__} subclasses {base.__name__}, which is HTTP; for gRPC subclass {grpc_class.__name__}"
    )


class GraspClient(_Base):
    """url: the service (``http://host:8000``; with ``transport="grpc"`` its gRPC ``host:50051``);
    api_key: sent as X-API-Key; timeout: seconds per request (a job's wait is split into long polls
    below it); transport: "http" (the default), "grpc" (needs the grpc extra), or an httpx
    transport (tests, proxies). Both transports return the same results and raise the same errors."""

    def __new__(
        cls,
        url: str = "http://127.0.0.1:8000",
        api_key: str | None = None,
        timeout: float = 60.0,
        retry: RetryPolicy | None = None,
        transport: httpx.BaseTransport | str | None = "http",
    ):
        if _transport_kind(transport) == "grpc":
            from .grpc_client import GrpcGraspClient

            cls = _grpc_class(cls, GraspClient, GrpcGraspClient)
        return super().__new__(cls)

    def __init__(
        self,
        url: str = "http://127.0.0.1:8000",
        api_key: str | None = None,
        timeout: float = 60.0,
        retry: RetryPolicy | None = None,
        transport: httpx.BaseTransport | str | None = "http",
    ):
        super().__init__(url, api_key, timeout, retry)
        self._http = httpx.Client(
            base_url=self.url,
            headers=self._headers,
            timeout=timeout,
            transport=None if isinstance(transport, str) else transport,
        )

    def close(self) -> None:
        self._http.close()

    def __enter__(self) -> GraspClient:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def _send(self, method: str, path: str, **kw) -> httpx.Response:
        for attempt in range(self.retry.attempts):
            try:
                r = self._http.request(method, path, **kw)
            except httpx.ConnectError:
                pause = self._retry_pause(attempt, None)
                if pause is None:
                    raise
            else:
                pause = self._retry_pause(attempt, r.status_code, _retry_after(r))
                if pause is None:
                    return _check(r)
            time.sleep(pause)
        raise AssertionError("unreachable")

    # --- the service ---
    def info(self) -> dict:
        return self._send("GET", "/info").json()

    def ready(self) -> bool:
        try:
            return self._http.get("/readyz").status_code == 200
        except httpx.HTTPError:
            return False

    def contact_maps(self, cloud, n_samples: int = 1, seed: int = 0, units: str = "m") -> ContactMaps:
        """Per-fingertip contact maps of a cloud (or mesh file): (n_samples, N) labels."""
        parts = request_parts(cloud, {"units": units, "n_samples": n_samples, "seed": seed})
        return ContactMaps.from_json(self._send("POST", "/contact_maps", **parts).json())

    def submit(self, cloud, **options) -> Job:
        """Queue a grasp job; options as in :func:`graingrasp_client.inputs.options_body`."""
        return Job.from_json(self._send("POST", "/grasp", **request_parts(cloud, options_body(**options))).json())

    def job(self, job_id: str) -> Job:
        return Job.from_json(self._send("GET", f"/jobs/{job_id}").json())

    def cancel(self, job_id: str) -> Job:
        return Job.from_json(self._send("DELETE", f"/jobs/{job_id}").json())

    def result(
        self, job_id: str, timeout: float | None = None, progress: Progress | None = None, poll_s: float = 0.5
    ) -> GraspResult:
        """Wait for the job and return its grasp; JobFailed / JobCancelled / GraspTimeout otherwise.
        With ``progress`` it polls every ``poll_s`` to report; without, it long-polls."""
        deadline = self._deadline(timeout)
        while True:
            left, wait = self._poll(deadline, progress)
            job = Job.from_json(
                self._send("GET", f"/jobs/{job_id}", params={"wait": wait}, timeout=self._timeout + wait).json()
            )
            result = self._polled(job, job_id, deadline, timeout, progress)
            if result is not None:
                return result
            if progress is not None:
                time.sleep(min(poll_s, left))

    def grasp(self, cloud, *, timeout: float | None = None, progress: Progress | None = None, **options) -> GraspResult:
        """Submit and wait: one grasp for a cloud (N, 3), a .npy or mesh path, or a trimesh.Trimesh."""
        return self.result(self.submit(cloud, **options).id, timeout=timeout, progress=progress)

    def hand_mesh(self, job_id: str, fmt: str = "obj") -> bytes:
        """The chosen hand as OBJ, PLY or GLB bytes (request frame and units)."""
        return self._send("GET", f"/jobs/{job_id}/hand.{fmt}").content


class AsyncGraspClient(_Base):
    """GraspClient's methods as coroutines (``transport="grpc"`` too)."""

    def __new__(
        cls,
        url: str = "http://127.0.0.1:8000",
        api_key: str | None = None,
        timeout: float = 60.0,
        retry: RetryPolicy | None = None,
        transport: httpx.AsyncBaseTransport | str | None = "http",
    ):
        if _transport_kind(transport) == "grpc":
            from .grpc_client import AsyncGrpcGraspClient

            cls = _grpc_class(cls, AsyncGraspClient, AsyncGrpcGraspClient)
        return super().__new__(cls)

    def __init__(
        self,
        url: str = "http://127.0.0.1:8000",
        api_key: str | None = None,
        timeout: float = 60.0,
        retry: RetryPolicy | None = None,
        transport: httpx.AsyncBaseTransport | str | None = "http",
    ):
        super().__init__(url, api_key, timeout, retry)
        self._http = httpx.AsyncClient(
            base_url=self.url,
            headers=self._headers,
            timeout=timeout,
            transport=None if isinstance(transport, str) else transport,
        )

    async def aclose(self) -> None:
        await self._http.aclose()

    async def __aenter__(self) -> AsyncGraspClient:
        return self

    async def __aexit__(self, *exc) -> None:
        await self.aclose()

    async def _send(self, method: str, path: str, **kw) -> httpx.Response:
        for attempt in range(self.retry.attempts):
            try:
                r = await self._http.request(method, path, **kw)
            except httpx.ConnectError:
                pause = self._retry_pause(attempt, None)
                if pause is None:
                    raise
            else:
                pause = self._retry_pause(attempt, r.status_code, _retry_after(r))
                if pause is None:
                    return _check(r)
            await asyncio.sleep(pause)
        raise AssertionError("unreachable")

    async def info(self) -> dict:
        return (await self._send("GET", "/info")).json()

    async def ready(self) -> bool:
        try:
            return (await self._http.get("/readyz")).status_code == 200
        except httpx.HTTPError:
            return False

    async def contact_maps(self, cloud, n_samples: int = 1, seed: int = 0, units: str = "m") -> ContactMaps:
        parts = request_parts(cloud, {"units": units, "n_samples": n_samples, "seed": seed})
        return ContactMaps.from_json((await self._send("POST", "/contact_maps", **parts)).json())

    async def submit(self, cloud, **options) -> Job:
        parts = request_parts(cloud, options_body(**options))
        return Job.from_json((await self._send("POST", "/grasp", **parts)).json())

    async def job(self, job_id: str) -> Job:
        return Job.from_json((await self._send("GET", f"/jobs/{job_id}")).json())

    async def cancel(self, job_id: str) -> Job:
        return Job.from_json((await self._send("DELETE", f"/jobs/{job_id}")).json())

    async def result(
        self, job_id: str, timeout: float | None = None, progress: Progress | None = None, poll_s: float = 0.5
    ) -> GraspResult:
        deadline = self._deadline(timeout)
        while True:
            left, wait = self._poll(deadline, progress)
            r = await self._send("GET", f"/jobs/{job_id}", params={"wait": wait}, timeout=self._timeout + wait)
            result = self._polled(Job.from_json(r.json()), job_id, deadline, timeout, progress)
            if result is not None:
                return result
            if progress is not None:
                await asyncio.sleep(min(poll_s, left))

    async def grasp(
        self, cloud, *, timeout: float | None = None, progress: Progress | None = None, **options
    ) -> GraspResult:
        job = await self.submit(cloud, **options)
        return await self.result(job.id, timeout=timeout, progress=progress)

    async def hand_mesh(self, job_id: str, fmt: str = "obj") -> bytes:
        return (await self._send("GET", f"/jobs/{job_id}/hand.{fmt}")).content
