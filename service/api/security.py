"""Optional API keys: off when the settings list none; otherwise every route that does work needs
the X-API-Key header to equal one of them."""

from __future__ import annotations

from fastapi import Request, Security
from fastapi.security import APIKeyHeader

from ..auth import key_matches, owner_of
from ..errors import Unauthorized

HEADER = "X-API-Key"
_scheme = APIKeyHeader(name=HEADER, auto_error=False, description="needed when the service has API keys set")


def require_key(request: Request, key: str | None = Security(_scheme)) -> str | None:
    """The key's owner id for the job store (a digest of the key), or None when keys are off."""
    keys = request.app.state.settings.api_keys
    if not keys:
        return None
    if not key_matches(key, keys):
        raise Unauthorized(f"send a valid API key in the {HEADER} header" if key is None else "the API key is wrong")
    return owner_of(key)
