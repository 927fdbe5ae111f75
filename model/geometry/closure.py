"""Closing open boundaries of a triangle mesh (MANO's open wrist) so inside tests and volumes work."""

from __future__ import annotations

import numpy as np


def boundary_loops(faces: np.ndarray) -> list[list[int]]:
    """Boundary loops as ordered vertex lists, following each face's winding along its open edges."""
    edges = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    present = {(int(a), int(b)) for a, b in edges}
    nxt: dict[int, int] = {}
    for a, b in present:
        if (b, a) not in present:
            nxt[a] = b
    loops, seen = [], set()
    for start in sorted(nxt):
        if start in seen:
            continue
        loop, v = [], start
        while v not in seen and v in nxt:
            seen.add(v)
            loop.append(v)
            v = nxt[v]
        if len(loop) >= 3:
            loops.append(loop)
    return loops


def close_boundaries(vertices: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Cap every boundary loop with a fan around its centroid, keeping the orientation consistent.

    vertices: (V, 3); faces: (F, 3). Returns (V + L, 3) and (F + sum of loop lengths, 3); the
    original vertices keep their indices. A closed mesh comes back unchanged.
    """
    v = np.asarray(vertices, dtype=np.float64)
    f = np.asarray(faces, dtype=np.int64)
    new_v, new_f = [v], [f]
    n = len(v)
    for loop in boundary_loops(f):
        c = n
        n += 1
        new_v.append(v[loop].mean(0, keepdims=True))
        ring = np.asarray(loop)
        # The open edge a->b belongs to an existing face, so the cap uses b->a.
        new_f.append(np.stack([np.roll(ring, -1), ring, np.full(len(ring), c)], 1))
    return np.concatenate(new_v), np.concatenate(new_f)
