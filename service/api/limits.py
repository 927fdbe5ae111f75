"""A cap on request bodies (neither FastAPI nor uvicorn has one): 413 before reading a body whose
Content-Length is over it, and 413 as soon as a streamed body passes it."""

from __future__ import annotations

import asyncio
import json

from ..errors import PayloadTooLarge, RequestTimeout

#: Most of a refused body read before answering; bigger ones are cut off.
DRAIN_LIMIT = 256 * 1024 * 1024


class BodyLimit:
    """Pure ASGI middleware. limit: bytes; timeout_s: the longest wait for the next part of a body
    (a client that stalls or drips holds a connection, not the service: 408)."""

    def __init__(self, app, limit: int, timeout_s: float = 30.0):
        self.app, self.limit, self.timeout_s = app, limit, timeout_s

    async def __call__(self, scope, receive, send):
        if scope["type"] != "http":
            return await self.app(scope, receive, send)
        for name, value in scope.get("headers", ()):
            if name == b"content-length":
                try:
                    declared = int(value)
                except ValueError:
                    declared = 0
                if declared > self.limit:
                    return await self._refuse(scope, receive, send)
        seen = 0

        async def counted():
            nonlocal seen
            try:
                msg = await asyncio.wait_for(receive(), self.timeout_s)
            except TimeoutError:
                raise RequestTimeout(self.timeout_s) from None
            if msg["type"] == "http.request":
                seen += len(msg.get("body", b""))
                if seen > self.limit:
                    # Raised inside the endpoint's body read; the problem handler answers 413.
                    raise PayloadTooLarge(self.limit)
            return msg

        await self.app(scope, counted, send)

    async def _refuse(self, scope, receive, send):
        # Read (and drop) what the client is sending before answering: a client still writing
        # when the connection closes sees a broken pipe instead of the 413 (urllib does).
        drained, more = 0, True
        while more and drained < DRAIN_LIMIT:
            msg = await receive()
            if msg["type"] != "http.request":
                break
            drained += len(msg.get("body", b""))
            more = msg.get("more_body", False)
        body = json.dumps(
            {
                "type": "/problems/payload-too-large",
                "title": "Request body too large",
                "status": 413,
                "detail": f"the request body exceeds {self.limit} bytes",
                "instance": scope.get("path", ""),
            }
        ).encode()
        await send(
            {
                "type": "http.response.start",
                "status": 413,
                "headers": [
                    (b"content-type", b"application/problem+json"),
                    (b"content-length", str(len(body)).encode()),
                    (b"connection", b"close"),
                ],
            }
        )
        await send({"type": "http.response.body", "body": body})
