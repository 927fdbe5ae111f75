"""Every error the API returns is problem+json (RFC 9457): type, title, status, detail, instance,
and for bad input the offending ``field`` and a list of ``errors`` [{field, message}].

The mapping from our exceptions to statuses lives here and nowhere else.
"""

from __future__ import annotations

import logging

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from pydantic import ValidationError
from starlette.exceptions import HTTPException as StarletteHTTPException

from model.errors import GrainGraspError, InputError

from ..errors import (
    JobNotDone,
    JobNotFound,
    NotReady,
    PayloadTooLarge,
    QueueFull,
    RequestTimeout,
    Unauthorized,
    UnsupportedMediaType,
)

log = logging.getLogger("graingrasp.api")
MEDIA_TYPE = "application/problem+json"

#: exception type -> (status, slug, title); the first match in order wins.
_MAPPING: list[tuple[type[Exception], int, str, str]] = [
    (UnsupportedMediaType, 415, "unsupported-media-type", "Unsupported content type"),
    (InputError, 422, "invalid-input", "Invalid input"),
    (JobNotFound, 404, "job-not-found", "No such job"),
    (JobNotDone, 409, "job-not-done", "The job has not succeeded"),
    (QueueFull, 429, "queue-full", "Too many jobs waiting"),
    (NotReady, 503, "not-ready", "Service not ready"),
    (Unauthorized, 401, "unauthorized", "Missing or wrong API key"),
    (PayloadTooLarge, 413, "payload-too-large", "Request body too large"),
    (RequestTimeout, 408, "request-timeout", "Request body too slow"),
    (GrainGraspError, 400, "bad-request", "Bad request"),
]


def problem(
    status: int, slug: str, title: str, detail: str, instance: str, headers: dict | None = None, **extra
) -> JSONResponse:
    body = {"type": f"/problems/{slug}", "title": title, "status": status, "detail": detail, "instance": instance}
    body.update({k: v for k, v in extra.items() if v is not None})
    return JSONResponse(body, status_code=status, media_type=MEDIA_TYPE, headers=headers)


def field_path(loc) -> str:
    """('body', 'points', 3, 1) -> 'points[3][1]'."""
    out = ""
    for part in loc:
        if part in ("body", "query", "path", "header") and not out:
            continue
        out += f"[{part}]" if isinstance(part, int) else (f".{part}" if out else str(part))
    return out or "body"


def validation_problem(errors: list[dict], instance: str) -> JSONResponse:
    items = [{"field": field_path(e.get("loc", ())), "message": e.get("msg", "")} for e in errors]
    items = [i for i in items if i["field"]] or [{"field": "body", "message": "invalid"}]
    detail = "; ".join(f"{i['field']}: {i['message']}" for i in items[:5])
    if len(items) > 5:
        detail += f"; and {len(items) - 5} more"
    return problem(422, "invalid-input", "Invalid input", detail, instance, field=items[0]["field"], errors=items[:50])


def install(app: FastAPI) -> None:
    @app.exception_handler(GrainGraspError)
    async def _ours(request: Request, exc: GrainGraspError):
        status, slug, title = next((st, sl, ti) for cls, st, sl, ti in _MAPPING if isinstance(exc, cls))
        headers = None
        if isinstance(exc, QueueFull):
            headers = {"Retry-After": str(exc.retry_after_s)}
        elif isinstance(exc, NotReady):
            headers = {"Retry-After": "5"}
        elif isinstance(exc, Unauthorized):
            headers = {"WWW-Authenticate": 'ApiKey header="X-API-Key"'}
        field = getattr(exc, "field", None)
        errors = [{"field": field, "message": str(exc)}] if field else None
        return problem(status, slug, title, str(exc), request.url.path, headers, field=field, errors=errors)

    @app.exception_handler(RequestValidationError)
    async def _request(request: Request, exc: RequestValidationError):
        return validation_problem(list(exc.errors()), request.url.path)

    @app.exception_handler(ValidationError)
    async def _model(request: Request, exc: ValidationError):
        return validation_problem(exc.errors(include_url=False), request.url.path)

    @app.exception_handler(StarletteHTTPException)
    async def _http(request: Request, exc: StarletteHTTPException):
        slug = {404: "not-found", 405: "method-not-allowed"}.get(exc.status_code, "http-error")
        return problem(
            exc.status_code, slug, str(exc.detail), str(exc.detail), request.url.path, getattr(exc, "headers", None)
        )

    @app.exception_handler(Exception)
    async def _bug(request: Request, exc: Exception):
        # A bug, not the caller's fault: log it whole, tell the caller little.
        log.exception("unhandled error on %s", request.url.path)
        return problem(
            500, "internal", "Internal error", f"{type(exc).__name__}; see the service log", request.url.path
        )
