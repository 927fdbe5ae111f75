"""Python client of the GrainGrasp service, over HTTP or (``transport="grpc"``, the grpc extra)
gRPC. Needs httpx and numpy, never torch."""

from .client import AsyncGraspClient, GraspClient, RetryPolicy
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
from .results import Candidate, ContactMaps, GraspResult, Job

__version__ = "0.1.0"
__all__ = [
    "AsyncGraspClient",
    "CallTimeout",
    "Candidate",
    "Conflict",
    "ContactMaps",
    "GraspClient",
    "GraspClientError",
    "GraspResult",
    "GraspTimeout",
    "InvalidInput",
    "Job",
    "JobCancelled",
    "JobFailed",
    "NotFound",
    "ProblemError",
    "QueueFull",
    "RetryPolicy",
    "ServerError",
    "Unauthorized",
    "Unavailable",
]
