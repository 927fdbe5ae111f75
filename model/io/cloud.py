"""Object clouds from ``.npy`` arrays or meshes (``.obj .ply .stl .glb``), files or bytes.

``.npy`` is read without pickle (an object array or a pickled payload is refused); meshes are
loaded with trimesh and sampled uniformly over their surface with a seed.
"""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np

from ..errors import InputError

MESH_SUFFIXES = (".obj", ".ply", ".stl", ".glb")
DEFAULT_SAMPLES = 3000


def load_mesh(data: bytes, suffix: str, field: str = "file"):
    """Parse mesh bytes; returns a single trimesh.Trimesh (scenes are concatenated)."""
    import trimesh

    suffix = suffix.lower()
    if suffix not in MESH_SUFFIXES:
        raise InputError(f"unsupported mesh type {suffix!r}; expected one of {', '.join(MESH_SUFFIXES)}", field)
    try:
        mesh = trimesh.load(io.BytesIO(data), file_type=suffix[1:], force="mesh", process=True)
    except Exception as exc:  # trimesh raises many types on corrupt files
        raise InputError(f"could not read the {suffix} mesh ({type(exc).__name__}: {exc})", field) from None
    if not isinstance(mesh, trimesh.Trimesh) or len(mesh.faces) == 0 or len(mesh.vertices) < 3:
        raise InputError(f"the {suffix} file holds no triangles", field)
    if not np.all(np.isfinite(mesh.vertices)):
        raise InputError(f"the {suffix} mesh has NaN or Inf vertices", field)
    if mesh.area <= 0:
        raise InputError(f"the {suffix} mesh has zero surface area", field)
    return mesh


def sample_mesh(mesh, n: int = DEFAULT_SAMPLES, seed: int = 0) -> np.ndarray:
    """(n, 3) float64 points uniformly on the surface, reproducible under ``seed``."""
    import trimesh

    pts, _ = trimesh.sample.sample_surface(mesh, n, seed=seed)
    return np.asarray(pts, dtype=np.float64)


def load_npy(data: bytes, field: str = "file") -> np.ndarray:
    """Parse ``.npy`` bytes holding an (N, 3) numeric array, never unpickling."""
    try:
        arr = np.load(io.BytesIO(data), allow_pickle=False)
    except ValueError as exc:
        raise InputError(f".npy must hold a plain numeric array, not Python objects ({exc})", field) from None
    except Exception as exc:
        raise InputError(f"not a readable .npy file ({type(exc).__name__})", field) from None
    if not isinstance(arr, np.ndarray) or arr.dtype.kind not in "fiu":
        raise InputError(f".npy must hold numbers, got dtype {getattr(arr, 'dtype', type(arr))}", field)
    if arr.ndim != 2 or arr.shape[1] != 3:
        raise InputError(f".npy cloud must have shape (N, 3), got {arr.shape}", field)
    return arr.astype(np.float64)


def load_labels(data: bytes, field: str = "contact_map") -> np.ndarray:
    """Parse ``.npy`` bytes holding one contact label per point (checked later against the cloud)."""
    try:
        arr = np.load(io.BytesIO(data), allow_pickle=False)
    except Exception as exc:
        raise InputError(f"not a readable .npy label array ({type(exc).__name__}: {exc})", field) from None
    if not isinstance(arr, np.ndarray) or arr.ndim != 1 or arr.dtype.kind not in "fiu":
        raise InputError(f"contact map .npy must be a 1-D integer array, got {getattr(arr, 'shape', None)}", field)
    return arr


def load_cloud_file(path: str | Path, n: int = DEFAULT_SAMPLES, seed: int = 0) -> tuple[np.ndarray, object | None]:
    """A cloud from a file: .npy as it is, a mesh sampled to ``n`` points. Returns (points, mesh or None)."""
    p = Path(path)
    if not p.is_file():
        raise InputError(f"input file not found: {p}", field="input")
    data = p.read_bytes()
    if p.suffix.lower() == ".npy":
        return load_npy(data, field="input"), None
    mesh = load_mesh(data, p.suffix, field="input")
    return sample_mesh(mesh, n, seed), mesh
