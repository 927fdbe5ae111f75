"""Loading the configured hand model once per process, named and hashed for every response."""

from __future__ import annotations

from functools import lru_cache

from model.hand.asset import HandAsset, load_hand_asset


@lru_cache(maxsize=4)
def cached_hand_asset(spec: str, side: str = "right") -> HandAsset:
    return load_hand_asset(spec, side=side)
