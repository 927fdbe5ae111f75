"""Validation of the meshes the evaluation is given: shapes, dtypes, finiteness, index range, size."""

from __future__ import annotations

import numpy as np

from ..errors import InputError

#: Larger than any graspable object or hand: a mesh this big is almost always in the wrong units,
#: and voxelizing it at 0.5 cm would exhaust memory.
MAX_EXTENT_M = 2.0


def validate_mesh(vertices: object, faces: object, name: str) -> tuple[np.ndarray, np.ndarray]:
    """Check one triangle mesh and return it as ((V, 3) float64, (F, 3) int64), metres.

    name: "hand" or "obj"; errors name the argument ``{name}_vertices`` / ``{name}_faces``.
    Accepts anything ``np.asarray`` takes (lists, CPU tensors). Raises InputError for a wrong shape,
    non-numeric, NaN/Inf, non-integer or out-of-range faces, fewer than 3 vertices or 1 face, and
    meshes more than 2 m across.
    """
    vk, fk = f"{name}_vertices", f"{name}_faces"
    try:
        v = np.asarray(vertices, dtype=np.float64)
    except (TypeError, ValueError):
        raise InputError(f"{vk} must be a numeric (V, 3) array", field=vk) from None
    if v.ndim != 2 or v.shape[1] != 3 or len(v) < 3:
        raise InputError(f"{vk} must have shape (V, 3) with V >= 3, got {v.shape}", field=vk)
    if not np.all(np.isfinite(v)):
        bad = int((~np.isfinite(v)).any(1).sum())
        raise InputError(f"{vk} contain NaN or Inf ({bad} of {len(v)} rows)", field=vk)
    f = np.asarray(faces)
    if f.ndim != 2 or f.shape[1] != 3 or len(f) < 1:
        raise InputError(f"{fk} must have shape (F, 3) with F >= 1, got {f.shape}", field=fk)
    if f.dtype.kind == "f":
        if not np.all(np.isfinite(f)) or not np.all(f == np.round(f)):
            raise InputError(f"{fk} must hold integer vertex indices", field=fk)
    elif f.dtype.kind not in "iu":
        raise InputError(f"{fk} must hold integer vertex indices, got dtype {f.dtype}", field=fk)
    f = f.astype(np.int64)
    if f.min() < 0 or f.max() >= len(v):
        raise InputError(f"{fk} index vertices {f.min()}..{f.max()} but {vk} has {len(v)} rows", field=fk)
    extent = float(np.ptp(v[np.unique(f)], axis=0).max())
    if extent > MAX_EXTENT_M:
        raise InputError(f"{vk} span {extent:.3g} m; expected metres and under {MAX_EXTENT_M} m", field=vk)
    return np.ascontiguousarray(v), np.ascontiguousarray(f)
