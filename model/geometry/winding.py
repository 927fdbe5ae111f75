"""Generalised winding numbers: a robust inside test for closed (or nearly closed) triangle meshes.

Unlike ray parity, the winding number does not leak through near-parallel triangles or small gaps:
it is 1 inside a closed outward-oriented mesh, 0 outside and about 0.5 on the surface.

Each triangle's solid angle (van Oosterom & Strackee) is tan(Ω/2) = det / den with, for the
corners' offsets a, b, c from the query q,

    det = a · (b × c),   den = |a||b||c| + (a·b)|c| + (b·c)|a| + (c·a)|b|.

Both expand into what a query shares with every triangle: det = T − q·N with T = v0·(v1 × v2) and
N = v0×v1 + v1×v2 + v2×v0 fixed per face, and a·b = v0·v1 − q·(v0 + v1) + |q|² from the dot
products q·v of the query with each *vertex*. So a batch of queries costs two matrix products and
gathers from a (queries × vertices) table instead of a cross product and three norms per
(query, face corner): the same numbers (to ~1e-12 in float64 in a mesh-centred frame), about an
order of magnitude sooner.
"""

from __future__ import annotations

import numpy as np


def winding_numbers(points: np.ndarray, vertices: np.ndarray, faces: np.ndarray, chunk: int = 512) -> np.ndarray:
    """Winding number of each point with respect to a triangle mesh.

    points: (N, 3); vertices: (V, 3); faces: (F, 3) outward-oriented; all in the same units.
    Returns (N,) float64 (solid angles summed over faces, over 4 pi).
    """
    v = np.asarray(vertices, dtype=np.float64)
    f = np.asarray(faces, dtype=np.int64)
    centre = v.mean(0) if len(v) else np.zeros(3)
    v = v - centre  # small coordinates keep the expanded products' cancellation small
    pts = np.asarray(points, dtype=np.float64) - centre
    v0, v1, v2 = v[f[:, 0]], v[f[:, 1]], v[f[:, 2]]
    T = np.einsum("fk,fk->f", v0, np.cross(v1, v2))
    N = np.cross(v0, v1) + np.cross(v1, v2) + np.cross(v2, v0)  # (F, 3)
    vv = (v * v).sum(1)  # |v|²
    d01 = np.einsum("fk,fk->f", v0, v1)
    d12 = np.einsum("fk,fk->f", v1, v2)
    d20 = np.einsum("fk,fk->f", v2, v0)
    i0, i1, i2 = f[:, 0], f[:, 1], f[:, 2]
    out = np.empty(len(pts))
    for s in range(0, len(pts), chunk):
        q = pts[s : s + chunk]
        qq = (q * q).sum(1)[:, None]  # (n, 1)
        qv = q @ v.T  # (n, V)
        length = np.sqrt(np.maximum(vv[None] - 2.0 * qv + qq, 0.0))  # |v − q|
        la, lb, lc = length[:, i0], length[:, i1], length[:, i2]
        sa, sb, sc = qv[:, i0], qv[:, i1], qv[:, i2]
        ab = d01[None] - sa - sb + qq
        bc = d12[None] - sb - sc + qq
        ca = d20[None] - sc - sa + qq
        det = T[None] - q @ N.T
        den = la * lb * lc + ab * lc + bc * la + ca * lb
        out[s : s + chunk] = np.arctan2(det, den).sum(1) / (2 * np.pi)
    return out
