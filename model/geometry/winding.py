"""Generalised winding numbers: a robust inside test for closed (or nearly closed) triangle meshes.

Unlike ray parity, the winding number does not leak through near-parallel triangles or small gaps:
it is 1 inside a closed outward-oriented mesh, 0 outside and about 0.5 on the surface.
"""

from __future__ import annotations

import numpy as np


def winding_numbers(points: np.ndarray, vertices: np.ndarray, faces: np.ndarray, chunk: int = 128) -> np.ndarray:
    """Winding number of each point with respect to a triangle mesh.

    points: (N, 3); vertices: (V, 3); faces: (F, 3) outward-oriented; all in the same units.
    Returns (N,) float64 (van Oosterom & Strackee solid angles summed over faces, over 4 pi).
    """
    pts = np.asarray(points, dtype=np.float64)
    tri = np.asarray(vertices, dtype=np.float64)[np.asarray(faces)]  # (F, 3, 3)
    out = np.empty(len(pts))
    for s in range(0, len(pts), chunk):
        q = pts[s : s + chunk, None, None, :]
        r = tri[None] - q  # (n, F, 3, 3)
        a, b, c = r[:, :, 0], r[:, :, 1], r[:, :, 2]
        la, lb, lc = (np.linalg.norm(x, axis=-1) for x in (a, b, c))
        det = np.einsum("nfk,nfk->nf", a, np.cross(b, c))
        den = (
            la * lb * lc
            + np.einsum("nfk,nfk->nf", a, b) * lc
            + np.einsum("nfk,nfk->nf", b, c) * la
            + np.einsum("nfk,nfk->nf", c, a) * lb
        )
        out[s : s + chunk] = np.arctan2(det, den).sum(1) / (2 * np.pi)
    return out
