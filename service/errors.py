"""Errors of the service layer. The HTTP API maps them (and :mod:`model.errors`) to problem+json,
the gRPC server to status codes, each in one place."""

from __future__ import annotations

from model.errors import GrainGraspError, InputError


class ServiceError(GrainGraspError):
    """Base of the errors below."""


class JobNotFound(ServiceError):
    def __init__(self, job_id: str, ttl_s: float):
        super().__init__(f"no job {job_id!r}: it never existed or its result expired (results are kept {ttl_s:g} s)")
        self.job_id = job_id


class JobNotDone(ServiceError):
    """The operation needs a finished job (e.g. a hand mesh export)."""

    def __init__(self, job_id: str, state: str):
        super().__init__(f"job {job_id} is {state}: it has no hand to export")
        self.job_id, self.state = job_id, state


class QueueFull(ServiceError):
    def __init__(self, depth: int, retry_after_s: int, per_key: bool = False):
        what = f"this API key has {depth} jobs waiting" if per_key else f"the job queue is full ({depth} jobs waiting)"
        super().__init__(f"{what}; retry in about {retry_after_s} s")
        self.retry_after_s = retry_after_s


class NotReady(ServiceError):
    """Models or workers are not up (yet, or any more)."""


class Unauthorized(ServiceError):
    pass


class PayloadTooLarge(ServiceError):
    def __init__(self, limit: int):
        super().__init__(f"the request body exceeds {limit} bytes")
        self.limit = limit


class UnsupportedMediaType(InputError):
    """A body in a content type the route does not read."""


class StartupError(ServiceError):
    """The service can't start as configured (a port taken, say)."""


class RemoteError(ServiceError):
    """A call to a remote GrainGrasp service failed (the CLI's --server mode)."""


class RequestTimeout(ServiceError):
    def __init__(self, seconds: float):
        super().__init__(f"the request body did not arrive within {seconds:g} s")
