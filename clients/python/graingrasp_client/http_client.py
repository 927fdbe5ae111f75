"""The service's HTTP API as Python calls: :class:`HttpGraspClient` and its asyncio twin.

Both share the request building, the retry policy and the answer parsing; they differ only in how
they wait. Retries: 429 and 503 answers (no job was created) and connections that could not be
opened, with exponential backoff and the server's Retry-After when it gives one.
"""

from __future__ import annotations

import asyncio
import time

import httpx

from ._base import AsyncClient, Progress, RetryPolicy, SyncClient
from .errors import problem_error
from .inputs import GraspOptions, MapOptions, request_parts
from .results import ContactMaps, GraspResult, Job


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


class _Http:
    """What the two HTTP clients share: one httpx client (sync or async) at the service's URL."""

    _client = httpx.Client

    def __init__(
        self,
        url: str = "http://127.0.0.1:8000",
        api_key: str | None = None,
        timeout: float = 60.0,
        retry: RetryPolicy | None = None,
        transport: httpx.BaseTransport | httpx.AsyncBaseTransport | None = None,
    ):
        super().__init__(url, api_key, timeout, retry)  # the sync or async client's own
        self._http = self._client(base_url=self.url, headers=self._headers, timeout=timeout, transport=transport)


class HttpGraspClient(_Http, SyncClient):
    """url: the service (``http://host:8000``); api_key: sent as X-API-Key; timeout: seconds per
    request (a job's wait is split into long polls below it); transport: an httpx transport (tests,
    proxies) or None for httpx's own."""

    def close(self) -> None:
        self._http.close()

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

    def contact_maps(self, cloud, **options) -> ContactMaps:
        """Per-fingertip contact maps of a cloud (or mesh file): (n_samples, N) labels; options
        as in :class:`graingrasp_client.inputs.MapOptions`."""
        parts = request_parts(cloud, MapOptions(**options).body())
        return ContactMaps.from_json(self._send("POST", "/contact_maps", **parts).json())

    def submit(self, cloud, **options) -> Job:
        """Queue a grasp job; options as in :class:`graingrasp_client.inputs.GraspOptions`."""
        return Job.from_json(
            self._send("POST", "/grasp", **request_parts(cloud, GraspOptions(**options).body())).json()
        )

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

    def hand_mesh(self, job_id: str, fmt: str = "obj", grasp: int | None = None) -> bytes:
        """The chosen hand (or the grasp-th of ``n_grasps``, 0 the answer) as OBJ, PLY or GLB bytes
        (request frame and units)."""
        query = "" if grasp is None else f"?grasp={int(grasp)}"
        return self._send("GET", f"/jobs/{job_id}/hand.{fmt}{query}").content


class AsyncHttpGraspClient(_Http, AsyncClient):
    """HttpGraspClient's methods as coroutines (``transport``: an httpx async transport)."""

    _client = httpx.AsyncClient

    async def aclose(self) -> None:
        await self._http.aclose()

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

    async def contact_maps(self, cloud, **options) -> ContactMaps:
        parts = request_parts(cloud, MapOptions(**options).body())
        return ContactMaps.from_json((await self._send("POST", "/contact_maps", **parts)).json())

    async def submit(self, cloud, **options) -> Job:
        parts = request_parts(cloud, GraspOptions(**options).body())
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

    async def hand_mesh(self, job_id: str, fmt: str = "obj", grasp: int | None = None) -> bytes:
        query = "" if grasp is None else f"?grasp={int(grasp)}"
        return (await self._send("GET", f"/jobs/{job_id}/hand.{fmt}{query}")).content
