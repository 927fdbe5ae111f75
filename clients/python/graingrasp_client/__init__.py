"""Python client of the GrainGrasp service, over HTTP or (``transport="grpc"``, the grpc extra)
gRPC. Needs httpx and numpy, never torch."""

from ._base import ClientBase, RetryPolicy
from .client import AsyncGraspClient, GraspClient
from .errors import (
    CallTimeout,
    Conflict,
    GraspClientError,
    GraspTimeout,
    InvalidInput,
    JobCancelled,
    JobFailed,
    NotFound,
    ProblemError,
    QueueFull,
    ServerError,
    Unauthorized,
    Unavailable,
)
from .http_client import AsyncHttpGraspClient, HttpGraspClient
from .inputs import GraspOptions, MapOptions
from .results import Candidate, ContactMaps, GraspResult, Job

__version__ = "0.1.0"
__all__ = [
    "AsyncGraspClient",
    "AsyncHttpGraspClient",
    "CallTimeout",
    "Candidate",
    "ClientBase",
    "Conflict",
    "ContactMaps",
    "GraspClient",
    "GraspClientError",
    "GraspOptions",
    "GraspResult",
    "GraspTimeout",
    "HttpGraspClient",
    "InvalidInput",
    "Job",
    "JobCancelled",
    "JobFailed",
    "MapOptions",
    "NotFound",
    "ProblemError",
    "QueueFull",
    "RetryPolicy",
    "ServerError",
    "Unauthorized",
    "Unavailable",
]
