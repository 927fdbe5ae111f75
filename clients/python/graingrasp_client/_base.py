"""What every GrainGrasp client shares, whatever its transport: the retry policy, progress
callbacks, how a wait for a job is split into polls, and how an ended job becomes a result."""

from __future__ import annotations

import random
import time
from collections.abc import Callable
from dataclasses import dataclass

from .errors import GraspTimeout, JobCancelled, JobFailed
from .inputs import depth_input
from .results import GraspResult, Job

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


def finished(job: Job) -> GraspResult:
    """An ended job's grasp; JobFailed or JobCancelled when it has none."""
    if job.state == "failed":
        raise JobFailed(job)
    if job.state == "cancelled":
        raise JobCancelled(job)
    return GraspResult.from_json(job.id, job.raw["result"])


class ClientBase:
    """The base of every client: when to retry, and how a wait for a job is split into polls.
    url: the service; api_key: sent with every call; timeout: seconds per call."""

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
            return finished(job)
        if deadline is not None and time.monotonic() >= deadline:
            raise GraspTimeout(job_id, timeout)
        return None


class SyncClient(ClientBase):
    """What a blocking client adds over its transport's ``submit``, ``result`` and ``close``:
    submit-and-wait, and ``with``."""

    def grasp(self, cloud, *, timeout: float | None = None, progress: Progress | None = None, **options) -> GraspResult:
        """Submit and wait: one grasp for a cloud (N, 3), a .npy or mesh path, or a trimesh.Trimesh;
        options as in :class:`graingrasp_client.inputs.GraspOptions`."""
        return self.result(self.submit(cloud, **options).id, timeout=timeout, progress=progress)

    def grasp_depth(self, depth, intrinsics, mask=None, depth_units: str | None = None, **options) -> GraspResult:
        """One grasp of the object in a depth image (:func:`graingrasp_client.inputs.depth_input`):
        the result is in the camera's frame, metres; the fitted table is kept clear."""
        return self.grasp(depth_input(depth, intrinsics, mask, depth_units), **options)

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.close()


class AsyncClient(ClientBase):
    """SyncClient's additions as coroutines, and ``async with``."""

    async def submit(self, cloud, **options) -> Job:
        raise NotImplementedError

    async def result(self, job_id: str, timeout: float | None = None, progress: Progress | None = None) -> GraspResult:
        raise NotImplementedError

    async def aclose(self) -> None:
        raise NotImplementedError

    async def grasp(
        self, cloud, *, timeout: float | None = None, progress: Progress | None = None, **options
    ) -> GraspResult:
        job = await self.submit(cloud, **options)
        return await self.result(job.id, timeout=timeout, progress=progress)

    async def grasp_depth(self, depth, intrinsics, mask=None, depth_units: str | None = None, **options) -> GraspResult:
        return await self.grasp(depth_input(depth, intrinsics, mask, depth_units), **options)

    async def __aenter__(self):
        return self

    async def __aexit__(self, *exc) -> None:
        await self.aclose()
