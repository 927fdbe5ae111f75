"""``GraspClient(url, transport=...)`` and ``AsyncGraspClient(...)``: the client for a transport.

"http" (the default) or an httpx transport makes an :class:`~.http_client.HttpGraspClient`;
"grpc" (the grpc extra) makes a :class:`~.grpc_client.GrpcGraspClient`. Both have the same
methods, return the same results and raise the same errors; subclass the one you need directly.
"""

from __future__ import annotations

import httpx

from ._base import RetryPolicy
from .http_client import AsyncHttpGraspClient, HttpGraspClient


def _is_grpc(transport) -> bool:
    if transport == "grpc":
        return True
    if transport in ("http", None) or isinstance(transport, (httpx.BaseTransport, httpx.AsyncBaseTransport)):
        return False
    raise ValueError(f"transport must be 'http', 'grpc' or an httpx transport, got {transport!r}")


def _grpc_module():
    # Imported on first use: the HTTP client installs without grpcio (a missing extra raises
    # GraspClientError, naming the pip command).
    from . import grpc_client

    return grpc_client


def GraspClient(  # noqa: N802 (a factory that reads as the class it makes)
    url: str = "http://127.0.0.1:8000",
    api_key: str | None = None,
    timeout: float = 60.0,
    retry: RetryPolicy | None = None,
    transport: httpx.BaseTransport | str | None = "http",
):
    """url: the service (``http://host:8000``; with ``transport="grpc"`` its gRPC ``host:50051``
    or ``grpc://host:50051``); api_key: sent with every call; timeout: seconds per call (a job's
    wait is split below it); transport: "http", "grpc" or an httpx transport (tests, proxies).
    -> HttpGraspClient or GrpcGraspClient."""
    if _is_grpc(transport):
        return _grpc_module().GrpcGraspClient(url, api_key, timeout, retry)
    return HttpGraspClient(url, api_key, timeout, retry, None if isinstance(transport, str) else transport)


def AsyncGraspClient(  # noqa: N802
    url: str = "http://127.0.0.1:8000",
    api_key: str | None = None,
    timeout: float = 60.0,
    retry: RetryPolicy | None = None,
    transport: httpx.AsyncBaseTransport | str | None = "http",
):
    """GraspClient's asyncio twin -> AsyncHttpGraspClient or AsyncGrpcGraspClient."""
    if _is_grpc(transport):
        return _grpc_module().AsyncGrpcGraspClient(url, api_key, timeout, retry)
    return AsyncHttpGraspClient(url, api_key, timeout, retry, None if isinstance(transport, str) else transport)
