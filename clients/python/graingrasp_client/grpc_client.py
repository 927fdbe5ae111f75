"""The service over gRPC: :class:`GrpcGraspClient` and its asyncio twin (``GraspClient(url,
transport="grpc")`` makes them).

The same methods, results and errors as over HTTP. Waiting for a job follows its ``WatchJob``
stream (progress comes with every change, no polling); a stream the server drops (a restart) is
opened again under the retry policy. ``info()`` and ``hand_mesh()`` are HTTP routes with no gRPC
method: they raise, and a result's ``save_obj()`` writes the hand from its vertices and faces.
"""

from __future__ import annotations

import asyncio
import time

from . import grpc_transport as gt
from ._base import AsyncClient, Progress, RetryPolicy, SyncClient, finished
from .errors import GraspClientError, GraspTimeout
from .inputs import GraspOptions, MapOptions
from .results import ContactMaps, GraspResult, Job

grpc = gt.grpc
pb = gt.pb
#: Results with vertices and trajectories can pass grpc's 4 MiB default. Keepalive pings find a
#: server that went away silently while a watch without a deadline waits (the service accepts
#: pings every 20 s or more). Reconnection backs off to 5 s at most, not grpc's 120 s, so a
#: restarted service is found again within seconds.
CHANNEL_OPTIONS = (
    ("grpc.max_receive_message_length", 256 * 2**20),
    ("grpc.max_send_message_length", 256 * 2**20),
    ("grpc.keepalive_time_ms", 60_000),
    ("grpc.keepalive_timeout_ms", 20_000),
    ("grpc.initial_reconnect_backoff_ms", 500),
    ("grpc.max_reconnect_backoff_ms", 5_000),
)
HEALTH_CHECK = "/grpc.health.v1.Health/Check"
#: A serialized grpc.health.v1.HealthCheckResponse{status: SERVING}.
SERVING = b"\x08\x01"


def _no_route(name: str) -> GraspClientError:
    return GraspClientError(f"{name} is an HTTP route with no gRPC method: use transport='http' for it")


class _Grpc:
    """What the two gRPC clients share: the channel's method objects, when to call again, and the
    watch's bookkeeping."""

    _channel = None

    def __init__(
        self,
        url: str = "127.0.0.1:50051",
        api_key: str | None = None,
        timeout: float = 60.0,
        retry: RetryPolicy | None = None,
    ):
        super().__init__(url, api_key, timeout, retry)  # the sync or async client's own
        self.target = gt.target_of(url)
        self._metadata = gt.metadata(api_key)

    def _make_channel(self):
        raise NotImplementedError

    def _ensure_channel(self) -> None:
        if self._channel is None:
            self._channel = self._make_channel()

    def _method(self, name: str, request):
        self._ensure_channel()
        response_type, streams = gt.METHODS[name]
        make = self._channel.unary_stream if streams else self._channel.unary_unary
        return make(
            gt.SERVICE + name,
            request_serializer=type(request).SerializeToString,
            response_deserializer=response_type.FromString,
        )

    def _health(self):
        self._ensure_channel()
        return self._channel.unary_unary(HEALTH_CHECK)

    def _pause(self, attempt: int, method: str, exc: grpc.RpcError) -> float | None:
        """The pause before sending ``method`` again, or None when its failure stands."""
        if not gt.may_retry(method, exc):
            return None
        return self._retry_pause(attempt, gt.http_status(exc), gt.retry_after(exc))

    @staticmethod
    def _seen(message, progress: Progress | None) -> GraspResult | None:
        """A message of the watch: reported, and the result (or its error) once the job has ended."""
        job = Job.from_json(gt.job_json(message))
        if progress is not None and job.progress is not None:
            progress(job.progress, job)
        return finished(job) if job.done else None

    @staticmethod
    def _left(deadline: float | None) -> float | None:
        return None if deadline is None else deadline - time.monotonic()

    def _out_of_time(self, job: pb.Job, job_id: str, timeout: float | None, progress: Progress | None):
        """No time left: the job (read once more) may still have ended meanwhile."""
        result = self._seen(job, progress)
        if result is None:
            raise GraspTimeout(job_id, timeout)
        return result

    def _rewatch(self, breaks: int, job_id: str, timeout: float | None, exc: grpc.RpcError | None = None) -> float:
        """The pause before opening the watch again after ``breaks`` breaks in a row, this one with
        ``exc`` (None: the stream ended before the job did, the server is stopping). Raises when the
        failure stands: a timeout, an error that is not the server going away, or too many breaks."""
        if exc is not None:
            if exc.code() == grpc.StatusCode.DEADLINE_EXCEEDED and timeout is not None:
                raise GraspTimeout(job_id, timeout) from None
            if not gt.may_retry("WatchJob", exc):
                raise gt.error_of(exc) from None
        if breaks == self.retry.attempts - 1:
            if exc is not None:
                raise gt.error_of(exc) from None
            raise GraspClientError(f"the watch of job {job_id} kept ending early; the job is still on the server")
        return self.retry.pause(breaks, None)


class GrpcGraspClient(_Grpc, SyncClient):
    """HttpGraspClient's methods over gRPC; ``url`` is the service's gRPC ``host:port`` (or ``grpc://host:port``)."""

    def _make_channel(self):
        return grpc.insecure_channel(self.target, options=CHANNEL_OPTIONS)

    def close(self) -> None:
        if self._channel is not None:
            self._channel.close()

    def _call(self, name: str, request):
        call = self._method(name, request)
        for attempt in range(self.retry.attempts):
            try:
                return call(request, timeout=self._timeout, metadata=self._metadata)
            except grpc.RpcError as exc:
                pause = self._pause(attempt, name, exc)
                if pause is None:
                    raise gt.error_of(exc) from None
            time.sleep(pause)
        raise AssertionError("unreachable")

    def info(self) -> dict:
        raise _no_route("info()")

    def ready(self) -> bool:
        try:
            return self._health()(b"", timeout=self._timeout) == SERVING
        except grpc.RpcError:
            return False

    def contact_maps(self, cloud, **options) -> ContactMaps:
        request = gt.contact_maps_request(cloud, MapOptions(**options).body())
        r = self._call("ContactMaps", request)
        return ContactMaps.from_json(gt.contact_maps_json(r))

    def submit(self, cloud, **options) -> Job:
        return Job.from_json(
            gt.job_json(self._call("SubmitGrasp", gt.grasp_request(cloud, GraspOptions(**options).body())))
        )

    def job(self, job_id: str) -> Job:
        return Job.from_json(gt.job_json(self._call("GetJob", pb.JobRef(id=job_id))))

    def cancel(self, job_id: str) -> Job:
        return Job.from_json(gt.job_json(self._call("CancelJob", pb.JobRef(id=job_id))))

    def result(
        self, job_id: str, timeout: float | None = None, progress: Progress | None = None, poll_s: float = 0.5
    ) -> GraspResult:
        """Wait for the job (following its WatchJob stream) and return its grasp; JobFailed /
        JobCancelled / GraspTimeout otherwise. ``poll_s`` is unused: the stream reports every change.
        A watch that breaks off is opened again; the retry policy's attempts count breaks in a row."""
        deadline = self._deadline(timeout)
        ref = pb.JobRef(id=job_id)
        watch = self._method("WatchJob", ref)
        breaks = 0
        while True:
            left = self._left(deadline)
            if left is not None and left <= 0:
                return self._out_of_time(self._call("GetJob", ref), job_id, timeout, progress)
            try:
                for message in watch(ref, timeout=left, metadata=self._metadata):
                    breaks = 0
                    result = self._seen(message, progress)
                    if result is not None:
                        return result
            except grpc.RpcError as exc:
                pause = self._rewatch(breaks, job_id, timeout, exc)
            else:
                pause = self._rewatch(breaks, job_id, timeout)
            time.sleep(pause)
            breaks += 1

    def hand_mesh(self, job_id: str, fmt: str = "obj") -> bytes:
        raise _no_route("hand_mesh()")


class AsyncGrpcGraspClient(_Grpc, AsyncClient):
    """GrpcGraspClient's methods as coroutines, over grpc.aio. Its channel is made on the first
    call, inside the event loop that uses it (an aio channel belongs to the loop it was made in)."""

    _loop = None

    def _make_channel(self):
        return grpc.aio.insecure_channel(self.target, options=CHANNEL_OPTIONS)

    def _ensure_channel(self) -> None:
        # A new event loop (a second asyncio.run) needs a new channel; the old one died with its loop.
        loop = asyncio.get_running_loop()
        if self._channel is None or self._loop is not loop:
            self._channel, self._loop = self._make_channel(), loop

    async def aclose(self) -> None:
        if self._channel is not None:
            await self._channel.close()
            self._channel = None

    async def _call(self, name: str, request):
        call = self._method(name, request)
        for attempt in range(self.retry.attempts):
            try:
                return await call(request, timeout=self._timeout, metadata=self._metadata)
            except grpc.RpcError as exc:
                pause = self._pause(attempt, name, exc)
                if pause is None:
                    raise gt.error_of(exc) from None
            await asyncio.sleep(pause)
        raise AssertionError("unreachable")

    async def info(self) -> dict:
        raise _no_route("info()")

    async def ready(self) -> bool:
        try:
            return await self._health()(b"", timeout=self._timeout) == SERVING
        except grpc.RpcError:
            return False

    async def contact_maps(self, cloud, **options) -> ContactMaps:
        request = gt.contact_maps_request(cloud, MapOptions(**options).body())
        r = await self._call("ContactMaps", request)
        return ContactMaps.from_json(gt.contact_maps_json(r))

    async def submit(self, cloud, **options) -> Job:
        request = gt.grasp_request(cloud, GraspOptions(**options).body())
        return Job.from_json(gt.job_json(await self._call("SubmitGrasp", request)))

    async def job(self, job_id: str) -> Job:
        return Job.from_json(gt.job_json(await self._call("GetJob", pb.JobRef(id=job_id))))

    async def cancel(self, job_id: str) -> Job:
        return Job.from_json(gt.job_json(await self._call("CancelJob", pb.JobRef(id=job_id))))

    async def result(
        self, job_id: str, timeout: float | None = None, progress: Progress | None = None, poll_s: float = 0.5
    ) -> GraspResult:
        deadline = self._deadline(timeout)
        ref = pb.JobRef(id=job_id)
        watch = self._method("WatchJob", ref)
        breaks = 0
        while True:
            left = self._left(deadline)
            if left is not None and left <= 0:
                return self._out_of_time(await self._call("GetJob", ref), job_id, timeout, progress)
            try:
                async for message in watch(ref, timeout=left, metadata=self._metadata):
                    breaks = 0
                    result = self._seen(message, progress)
                    if result is not None:
                        return result
            except grpc.RpcError as exc:
                pause = self._rewatch(breaks, job_id, timeout, exc)
            else:
                pause = self._rewatch(breaks, job_id, timeout)
            await asyncio.sleep(pause)
            breaks += 1

    async def hand_mesh(self, job_id: str, fmt: str = "obj") -> bytes:
        raise _no_route("hand_mesh()")
