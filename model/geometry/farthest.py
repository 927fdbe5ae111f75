"""Farthest-point subsampling: evenly spread subsets of a point set."""

from __future__ import annotations

import numpy as np

from ..errors import InputError


def farthest_point_ids(points: np.ndarray, n: int, start: int = 0) -> np.ndarray:
    """(n,) int64 ids of a farthest-point subsample of ``points`` (M, 3), deterministic from ``start``."""
    pts = np.asarray(points, dtype=np.float64)
    if not 0 < n <= len(pts):
        raise InputError(f"cannot take {n} of {len(pts)} points", "n")
    ids = np.empty(n, dtype=np.int64)
    ids[0] = start
    d = np.linalg.norm(pts - pts[start], axis=1)
    for i in range(1, n):
        ids[i] = int(np.argmax(d))
        d = np.minimum(d, np.linalg.norm(pts - pts[ids[i]], axis=1))
    return ids
