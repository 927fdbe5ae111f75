"""API-key checking shared by the HTTP and gRPC servers."""

from __future__ import annotations

import hashlib
import hmac


def key_matches(given: str | None, keys: list[str]) -> bool:
    """Constant time in the key's content: every configured key is compared, none short-circuits."""
    if given is None:
        return False
    g = given.encode()
    ok = False
    for k in keys:
        ok |= hmac.compare_digest(g, k.encode())
    return ok


def owner_of(key: str) -> str:
    """What the job store keeps of a key (a digest, never the key): jobs are visible to it alone."""
    return hashlib.sha256(key.encode()).hexdigest()[:16]
