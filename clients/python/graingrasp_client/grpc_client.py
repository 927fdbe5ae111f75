"""GraspClient and AsyncGraspClient over gRPC: what ``transport="grpc"`` makes.

The same methods, results and errors as over HTTP. Waiting for a job follows its ``WatchJob``
stream (progress comes with every change, no polling); a stream the server drops (a restart) is
opened again under the retry policy. ``info()`` and ``hand_mesh()`` are HTTP routes with no gRPC
method: they raise, and a result's ``save_obj()`` writes the hand from its vertices and faces.
"""

from __future__ import annotations

import asyncio
import time

from . import grpc_transport as gt
from .client import AsyncGraspClient, GraspClient, Progress, RetryPolicy, _Base, _finished
from .errors import GraspClientError, GraspTimeout
from .inputs import options_body
from .results import ContactMaps, GraspResult, Job

grpc = gt.grpc
pb = gt.pb
#: Results with vertices and trajectories can pass grpc's 4 MiB default.
CHANNEL_OPTIONS = (("grpc.max_receive_message_length", 256 * 2**20), ("grpc.max_send_message_length", 256 * 2**20))
HEALTH_CHECK = "/grpc.health.v1.Health/Check"
#: A serialized grpc.health.v1.HealthCheckResponse{status: SERVING}.
SERVING = b"\x08\x01"


def _no_route(name: str) -> GraspClientError:
    return GraspClientError(f"{name} is an HTTP route with no gRPC method: use transport='http' for it")


class _Grpc:
    """What the two gRPC clients share: the channel's method objects and the answers' parsing."""

    def _open(self, url: str, api_key: str | None, channel) -> None:
        self.target = gt.target_of(url)
        self._metadata = gt.metadata(api_key)
        self._channel = channel
        self._http = None

    def _method(self, name: str, request):
        response_type, streams = gt.METHODS[name]
        make = self._channel.unary_stream if streams else self._channel.unary_unary
        return make(gt.SERVICE + name, request_serializer=type(request).SerializeToString,
                    response_deserializer=response_type.FromString)  # fmt: skip

    def _health(self):
        return self._channel.unary_unary(HEALTH_CHECK)

    @staticmethod
    def _seen(message, progress: Progress | None) -> GraspResult | None:
        """A message of the watch: reported, and the result (or its error) once the job has ended."""
        job = Job.from_json(gt.job_json(message))
        if progress is not None and job.progress is not None:
            progress(job.progress, job)
        return _finished(job) if job.done else None

    @staticmethod
    def _watch_failure(exc: grpc.RpcError, job_id: str, timeout: float | None):
        """The error to raise for a broken watch, or None to open it again."""
        if exc.code() == grpc.StatusCode.DEADLINE_EXCEEDED and timeout is not None:
            return GraspTimeout(job_id, timeout)
        return None if gt.http_status(exc) in (None, 503) else gt.error_of(exc)


class GrpcGraspClient(_Grpc, GraspClient):
    """GraspClient over gRPC; ``url`` is the service's gRPC ``host:port`` (or ``grpc://host:port``)."""

    def __init__(self, url: str = "127.0.0.1:50051", api_key: str | None = None, timeout: float = 60.0,
                 retry: RetryPolicy | None = None, transport: str = "grpc"):  # fmt: skip
        _Base.__init__(self, url, api_key, timeout, retry)
        self._open(url, api_key, grpc.insecure_channel(gt.target_of(url), options=CHANNEL_OPTIONS))

    def close(self) -> None:
        self._channel.close()

    def _call(self, name: str, request):
        call = self._method(name, request)
        for attempt in range(self.retry.attempts):
            try:
                return call(request, timeout=self._timeout, metadata=self._metadata)
            except grpc.RpcError as exc:
                pause = self._retry_pause(attempt, gt.http_status(exc), gt.retry_after(exc))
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

    def contact_maps(self, cloud, n_samples: int = 1, seed: int = 0, units: str = "m") -> ContactMaps:
        r = self._call("ContactMaps", gt.contact_maps_request(cloud, units, n_samples, seed))
        return ContactMaps.from_json(gt.contact_maps_json(r))

    def submit(self, cloud, **options) -> Job:
        return Job.from_json(gt.job_json(self._call("SubmitGrasp", gt.grasp_request(cloud, options_body(**options)))))

    def job(self, job_id: str) -> Job:
        return Job.from_json(gt.job_json(self._call("GetJob", pb.JobRef(id=job_id))))

    def cancel(self, job_id: str) -> Job:
        return Job.from_json(gt.job_json(self._call("CancelJob", pb.JobRef(id=job_id))))

    def result(self, job_id: str, timeout: float | None = None, progress: Progress | None = None,
               poll_s: float = 0.5) -> GraspResult:  # fmt: skip
        """Wait for the job (following its WatchJob stream) and return its grasp; JobFailed /
        JobCancelled / GraspTimeout otherwise. ``poll_s`` is unused: the stream reports every change."""
        deadline = self._deadline(timeout)
        ref = pb.JobRef(id=job_id)
        watch = self._method("WatchJob", ref)
        for attempt in range(self.retry.attempts):
            left = None if deadline is None else max(0.0, deadline - time.monotonic())
            try:
                for message in watch(ref, timeout=left, metadata=self._metadata):
                    result = self._seen(message, progress)
                    if result is not None:
                        return result
            except grpc.RpcError as exc:
                failure = self._watch_failure(exc, job_id, timeout)
                if failure is not None or attempt == self.retry.attempts - 1:
                    raise failure or gt.error_of(exc) from None
                time.sleep(self.retry.pause(attempt, gt.retry_after(exc)))
        raise GraspClientError(f"the watch of job {job_id} kept breaking off; it is still on the server")

    def hand_mesh(self, job_id: str, fmt: str = "obj") -> bytes:
        raise _no_route("hand_mesh()")


class AsyncGrpcGraspClient(_Grpc, AsyncGraspClient):
    """AsyncGraspClient over gRPC (grpc.aio)."""

    def __init__(self, url: str = "127.0.0.1:50051", api_key: str | None = None, timeout: float = 60.0,
                 retry: RetryPolicy | None = None, transport: str = "grpc"):  # fmt: skip
        _Base.__init__(self, url, api_key, timeout, retry)
        self._open(url, api_key, grpc.aio.insecure_channel(gt.target_of(url), options=CHANNEL_OPTIONS))

    async def aclose(self) -> None:
        await self._channel.close()

    async def _call(self, name: str, request):
        call = self._method(name, request)
        for attempt in range(self.retry.attempts):
            try:
                return await call(request, timeout=self._timeout, metadata=self._metadata)
            except grpc.RpcError as exc:
                pause = self._retry_pause(attempt, gt.http_status(exc), gt.retry_after(exc))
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

    async def contact_maps(self, cloud, n_samples: int = 1, seed: int = 0, units: str = "m") -> ContactMaps:
        r = await self._call("ContactMaps", gt.contact_maps_request(cloud, units, n_samples, seed))
        return ContactMaps.from_json(gt.contact_maps_json(r))

    async def submit(self, cloud, **options) -> Job:
        request = gt.grasp_request(cloud, options_body(**options))
        return Job.from_json(gt.job_json(await self._call("SubmitGrasp", request)))

    async def job(self, job_id: str) -> Job:
        return Job.from_json(gt.job_json(await self._call("GetJob", pb.JobRef(id=job_id))))

    async def cancel(self, job_id: str) -> Job:
        return Job.from_json(gt.job_json(await self._call("CancelJob", pb.JobRef(id=job_id))))

    async def result(self, job_id: str, timeout: float | None = None, progress: Progress | None = None,
                     poll_s: float = 0.5) -> GraspResult:  # fmt: skip
        deadline = self._deadline(timeout)
        ref = pb.JobRef(id=job_id)
        watch = self._method("WatchJob", ref)
        for attempt in range(self.retry.attempts):
            left = None if deadline is None else max(0.0, deadline - time.monotonic())
            try:
                async for message in watch(ref, timeout=left, metadata=self._metadata):
                    result = self._seen(message, progress)
                    if result is not None:
                        return result
            except grpc.RpcError as exc:
                failure = self._watch_failure(exc, job_id, timeout)
                if failure is not None or attempt == self.retry.attempts - 1:
                    raise failure or gt.error_of(exc) from None
                await asyncio.sleep(self.retry.pause(attempt, gt.retry_after(exc)))
        raise GraspClientError(f"the watch of job {job_id} kept breaking off; it is still on the server")

    async def hand_mesh(self, job_id: str, fmt: str = "obj") -> bytes:
        raise _no_route("hand_mesh()")
