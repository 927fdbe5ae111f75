"""Typed errors; the ones from the server carry its problem+json details."""

from __future__ import annotations


class GraspClientError(Exception):
    """Base of every error this package raises."""


class ProblemError(GraspClientError):
    """The server answered with an error: status, and its problem details (type, title, detail,
    field, errors)."""

    def __init__(self, status: int, problem: dict):
        self.status = status
        self.problem = problem
        self.type = problem.get("type")
        self.title = problem.get("title")
        self.detail = problem.get("detail") or problem.get("title") or f"HTTP {status}"
        self.field = problem.get("field")
        self.errors = problem.get("errors") or []
        super().__init__(f"{status} {self.detail}" + (f" (field {self.field})" if self.field else ""))


class InvalidInput(ProblemError):
    """422, 413 or 415: the request was refused; ``field`` names what was wrong."""


class Unauthorized(ProblemError):
    """401: a missing or wrong API key."""


class NotFound(ProblemError):
    """404: no such job, or its result expired."""


class Conflict(ProblemError):
    """409: e.g. a hand mesh of a job that has not succeeded."""


class QueueFull(ProblemError):
    """429: still full after the retries; ``retry_after`` is the server's last hint in seconds."""

    def __init__(self, status: int, problem: dict, retry_after: float | None):
        super().__init__(status, problem)
        self.retry_after = retry_after


class Unavailable(ProblemError):
    """503: the service is starting, stopping or has lost its broker (after the retries)."""


class CallTimeout(ProblemError, TimeoutError):
    """504 / DEADLINE_EXCEEDED: one call took longer than the client's ``timeout``. After a submit the
    job may or may not exist on the server."""


class ServerError(ProblemError):
    """5xx other than 503: a bug on the server; its log has the details."""


class JobFailed(GraspClientError):
    """The job ended failed; ``job`` is its last state, ``error`` its {type, detail, field}."""

    def __init__(self, job):
        self.job = job
        self.error = job.error or {}
        super().__init__(f"job {job.id} failed: {self.error.get('type')}: {self.error.get('detail')}")


class JobCancelled(GraspClientError):
    def __init__(self, job):
        self.job = job
        super().__init__(f"job {job.id} was cancelled")


class GraspTimeout(GraspClientError, TimeoutError):
    """The job did not end within the time given; it goes on running on the server (``job_id``)."""

    def __init__(self, job_id: str, seconds: float):
        self.job_id = job_id
        super().__init__(f"job {job_id} did not end within {seconds:g} s; it is still on the server")


_BY_STATUS = {
    401: Unauthorized,
    404: NotFound,
    409: Conflict,
    413: InvalidInput,
    415: InvalidInput,
    422: InvalidInput,
    503: Unavailable,
    504: CallTimeout,
}


def problem_error(status: int, body, retry_after: float | None = None) -> ProblemError:
    problem = body if isinstance(body, dict) else {"detail": str(body)[:500]}
    if status == 429:
        return QueueFull(status, problem, retry_after)
    cls = _BY_STATUS.get(status) or (ServerError if status >= 500 else ProblemError)
    return cls(status, problem)
