"""The gRPC server: ``graingrasp.v1.GraspService`` over the process's :class:`~service.runtime.Runtime`
(the HTTP API's job backend, hand and limits), plus standard health checking and reflection.

It runs on the event loop of ``graingrasp serve`` beside uvicorn, so servicer methods may touch the
job backend directly (it is single-threaded by design); only cloud decoding and mesh sampling go
to a thread.

Every GraspService method goes through :func:`_rpc`, the one place that checks the API key, maps
our exceptions to status codes and counts the call in ``graingrasp_grpc_requests``.
"""

from __future__ import annotations

import asyncio
import contextlib
import functools
import inspect
import logging

import grpc
from google.protobuf.message import DecodeError
from grpc_health.v1 import health, health_pb2, health_pb2_grpc
from grpc_reflection.v1alpha import reflection

from model.errors import GrainGraspError, InputError

from ..auth import key_matches, owner_of
from ..errors import JobNotDone, JobNotFound, NotReady, PayloadTooLarge, QueueFull, StartupError, Unauthorized
from ..jobs.spec import check_grasp
from ..runtime import Runtime
from . import convert
from . import graingrasp_pb2 as pb
from . import graingrasp_pb2_grpc as pb_grpc

log = logging.getLogger("graingrasp.grpc")

SERVICE_NAME = pb.DESCRIPTOR.services_by_name["GraspService"].full_name
#: Metadata key of the API key (gRPC metadata keys are lower case).
KEY_METADATA = "x-api-key"
#: Initial metadata of Grasp: the accepted job's id, before the wait.
JOB_ID_METADATA = "job-id"

#: The shortest ping interval a client may use (the SDK pings every 60 s).
KEEPALIVE_MIN_INTERVAL_MS = 20_000

Code = grpc.StatusCode
#: exception type -> status code; the first match in order wins (subclasses before their bases).
_MAPPING: list[tuple[type[Exception], grpc.StatusCode]] = [
    (InputError, Code.INVALID_ARGUMENT),
    (JobNotFound, Code.NOT_FOUND),
    (JobNotDone, Code.FAILED_PRECONDITION),
    (QueueFull, Code.RESOURCE_EXHAUSTED),
    (NotReady, Code.UNAVAILABLE),
    (Unauthorized, Code.UNAUTHENTICATED),
    (PayloadTooLarge, Code.RESOURCE_EXHAUSTED),
    (GrainGraspError, Code.INVALID_ARGUMENT),
]


def status_of(exc: Exception) -> tuple[grpc.StatusCode, str, tuple[tuple[str, str], ...]]:
    """(code, details, trailing metadata) for an exception a method raised."""
    code = next((c for cls, c in _MAPPING if isinstance(exc, cls)), None)
    if code is None:
        # A bug, not the caller's fault: log it whole, tell the caller little.
        log.error("unhandled error in a gRPC call", exc_info=exc)
        return Code.INTERNAL, f"{type(exc).__name__}; see the service log", ()
    trailing: list[tuple[str, str]] = []
    details = str(exc)
    field = getattr(exc, "field", None)
    field = convert.proto_field(field)
    if field:
        details = f"{field}: {details}"
        trailing.append(("field", field))
    if isinstance(exc, QueueFull):
        trailing.append(("retry-after", str(exc.retry_after_s)))
    elif isinstance(exc, NotReady):
        trailing.append(("retry-after", "5"))
    return code, details, tuple(trailing)


class Undecodable:
    """What a method receives instead of a request whose bytes are not a valid message, so the
    caller gets INVALID_ARGUMENT through :func:`_rpc` (grpc itself would answer UNKNOWN and log a
    traceback as if the service had a bug)."""

    def __init__(self, message_type: str, reason: str):
        self.message_type, self.reason = message_type, reason

    def error(self) -> InputError:
        return InputError(f"the request's bytes are not a valid {self.message_type} message ({self.reason})", "request")


def _lenient(parse):
    name = parse.__self__.DESCRIPTOR.full_name

    def deserialize(data: bytes):
        try:
            return parse(data)
        except DecodeError as exc:
            return Undecodable(name, str(exc).rsplit(": ", 1)[-1])

    return deserialize


def _rpc(method):
    """Wrap a servicer method ``(self, request, context, owner)`` (a coroutine, or an async generator
    for a server stream) into the ``(self, request, context)`` gRPC calls, with the key check, the
    error mapping and the call count around it. ``owner`` is the key's owner id, or None. Methods
    raise our exceptions and never call ``context.abort`` themselves: the status is decided here."""
    name = method.__name__

    if inspect.isasyncgenfunction(method):

        @functools.wraps(method)
        async def stream(self, request, context):
            code, failure = Code.OK, None
            try:
                owner = self._admit(request, context)
                # aclosing: closed here, not by the garbage collector, when the call is cancelled.
                async with contextlib.aclosing(method(self, request, context, owner)) as messages:
                    async for message in messages:
                        yield message
            except (asyncio.CancelledError, GeneratorExit):
                # The client went away (or the server is stopping): nothing to answer.
                code = Code.CANCELLED
                raise
            except Exception as exc:
                failure = status_of(exc)
                code = failure[0]
            finally:
                self._count(name, code)
            if failure is not None:
                await context.abort(*failure)

        return stream

    @functools.wraps(method)
    async def unary(self, request, context):
        code, failure = Code.OK, None
        try:
            return await method(self, request, context, self._admit(request, context))
        except asyncio.CancelledError:
            code = Code.CANCELLED
            raise
        except Exception as exc:
            failure = status_of(exc)
            code = failure[0]
        finally:
            self._count(name, code)
        await context.abort(*failure)

    return unary


class GraspServicer(pb_grpc.GraspServiceServicer):
    def __init__(self, runtime: Runtime):
        self.rt = runtime
        self.settings = runtime.settings

    # --- what _rpc uses ---
    def _owner(self, context) -> str | None:
        keys = self.settings.api_keys
        if not keys:
            return None
        given = next((v for k, v in context.invocation_metadata() or () if k == KEY_METADATA), None)
        if not key_matches(given, keys):
            raise Unauthorized(
                f"send a valid API key as {KEY_METADATA} metadata" if given is None else "the API key is wrong"
            )
        return owner_of(given)

    def _admit(self, request, context) -> str | None:
        """The key's owner, once the key is good and the request's bytes were a message."""
        owner = self._owner(context)
        if isinstance(request, Undecodable):
            raise request.error()
        return owner

    def _count(self, method: str, code: grpc.StatusCode) -> None:
        self.rt.metrics.grpc_requests.labels(method, code.name).inc()

    def _job(self, view) -> pb.Job:
        return convert.job_message(view, self.rt.faces(view.result))

    def _checked_spec(self, request: pb.GraspRequest):
        """Blocking (mesh sampling, the cloud's SVD): run in a thread."""
        return check_grasp(convert.grasp_spec(request, self.settings), self.settings)

    # --- the methods ---
    @_rpc
    async def ContactMaps(self, request, context, owner):
        args, notes = await asyncio.to_thread(convert.contact_maps_args, request, self.settings)
        maps = await self.rt.contact_maps(*args)
        return convert.contact_maps_message(maps, self.rt.pipeline.hand(args[-1]).identity(), notes)

    @_rpc
    async def Grasp(self, request, context, owner):
        wait = convert.wait_of(request, self.settings)
        spec = await asyncio.to_thread(self._checked_spec, request)
        view = await self.rt.backend.submit(spec, owner)
        # Sent before the wait: a caller whose deadline passes first still learns which job is its.
        await context.send_initial_metadata(((JOB_ID_METADATA, view.id),))
        return self._job(await self.rt.backend.wait(view.id, wait, owner))

    @_rpc
    async def SubmitGrasp(self, request, context, owner):
        if request.HasField("wait_s"):
            raise InputError("SubmitGrasp answers at once; wait_s is for Grasp", "wait_s")
        spec = await asyncio.to_thread(self._checked_spec, request)
        return self._job(await self.rt.backend.submit(spec, owner))

    @_rpc
    async def GetJob(self, request, context, owner):
        return self._job(await self.rt.backend.get(request.id, owner))

    @_rpc
    async def CancelJob(self, request, context, owner):
        return self._job(await self.rt.backend.cancel(request.id, owner))

    @_rpc
    async def WatchJob(self, request, context, owner):
        view = None
        # aclosing: a client that cancels mid-stream leaves no watcher behind in the backend.
        async with contextlib.aclosing(self.rt.backend.watch(request.id, owner)) as views:
            async for view in views:
                yield self._job(view)


async def start_grpc(runtime: Runtime, host: str, port: int) -> grpc.aio.Server:
    """Serve GraspService, health and reflection on ``host:port`` (insecure); returns the started server.

    Messages up to the settings' ``max_body_bytes`` are taken (larger ones fail with
    RESOURCE_EXHAUSTED, as HTTP answers 413). Raises StartupError when the port cannot be bound."""
    server = grpc.aio.server(
        options=[
            ("grpc.max_receive_message_length", runtime.settings.max_body_bytes),
            # Clients keep long WatchJob streams alive with pings (the SDK every 60 s); without this the
            # server would answer pings on a quiet stream with GOAWAY "too_many_pings".
            ("grpc.http2.min_recv_ping_interval_without_data_ms", KEEPALIVE_MIN_INTERVAL_MS),
            ("grpc.keepalive_permit_without_calls", 1),
        ]
    )
    _add_servicer(GraspServicer(runtime), server)
    health_servicer = health.aio.HealthServicer()
    health_pb2_grpc.add_HealthServicer_to_server(health_servicer, server)
    reflection.enable_server_reflection((SERVICE_NAME, health.SERVICE_NAME, reflection.SERVICE_NAME), server)
    address = f"[{host}]:{port}" if ":" in host and not host.startswith("[") else f"{host}:{port}"
    try:
        bound = server.add_insecure_port(address)
    except RuntimeError as exc:
        raise StartupError(f"could not listen for gRPC on {address}: {exc}") from None
    if not bound:
        raise StartupError(f"could not listen for gRPC on {address} (is the port taken?)")
    await server.start()
    # Kept on the server so the task lives as long as it does.
    server.graingrasp_health_task = asyncio.create_task(_follow_readiness(health_servicer, runtime))
    return server


class _Handlers:
    """Stands in for a server to catch the method table the generated code registers."""

    def add_generic_rpc_handlers(self, handlers) -> None:
        pass

    def add_registered_method_handlers(self, service: str, handlers: dict) -> None:
        self.table = handlers


def _add_servicer(servicer: GraspServicer, server: grpc.aio.Server) -> None:
    """The generated registration, with request deserializers that never raise (see Undecodable)."""
    caught = _Handlers()
    pb_grpc.add_GraspServiceServicer_to_server(servicer, caught)
    table = {
        name: h._replace(request_deserializer=_lenient(h.request_deserializer)) for name, h in caught.table.items()
    }
    server.add_generic_rpc_handlers((grpc.method_handlers_generic_handler(SERVICE_NAME, table),))
    server.add_registered_method_handlers(SERVICE_NAME, table)


async def _follow_readiness(servicer, runtime: Runtime, period_s: float = 1.0) -> None:
    """Health says SERVING while the job backend is ready (a worker is up), NOT_SERVING otherwise."""
    last = None
    while True:
        status = (
            health_pb2.HealthCheckResponse.SERVING
            if await runtime.backend.is_ready()
            else health_pb2.HealthCheckResponse.NOT_SERVING
        )
        if status != last:
            for service in ("", SERVICE_NAME):
                await servicer.set(service, status)
            last = status
        await asyncio.sleep(period_s)
