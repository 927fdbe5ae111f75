"""V-HACD convex decomposition of an object (pybullet's built-in ``vhacd``), cached on disk.

The decomposition is the slowest step of the simulation metric and the same object is evaluated
under many grasps, so each result is kept as a Wavefront OBJ (one ``o`` group per convex hull, which
pybullet's GEOM_MESH loads as a compound of hulls) named by the sha256 of the mesh and the
parameters. Writes go to a temporary file in the cache directory and are renamed into place, so
processes sharing a cache never see half a file; two processes missing the same entry at once both
compute it and the second rename harmlessly replaces the first.

V-HACD runs in a child Python process: it prints pages of progress to the C-level stdout (which
would corrupt a CLI's JSON output and a service's logs), and a crash inside it on a bad mesh must
not take the caller down.
"""

from __future__ import annotations

import hashlib
import json
import os
import subprocess
import sys
import tempfile
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from ..errors import ConvexDecompositionError
from .config import VhacdParams

#: Bumped when the cached file's meaning changes (e.g. what the mesh is centred on).
CACHE_FORMAT = "graingrasp-vhacd-1"
VHACD_TIMEOUT_S = 600.0

_CHILD = """
import json, sys
import pybullet
a = json.loads(sys.argv[1])
pybullet.vhacd(a["src"], a["dst"], a["log"], **a["params"])
"""


@dataclass(frozen=True)
class Decomposition:
    """path: OBJ of the convex hulls, in the frame of the mesh given; hulls: how many; key: the
    cache key (sha256 hex); cache_hit: whether it came from the cache."""

    path: Path
    hulls: int
    key: str
    cache_hit: bool


def decomposition_key(vertices: np.ndarray, faces: np.ndarray, params: VhacdParams) -> str:
    """sha256 of the mesh's float64 vertex and int64 face bytes and the V-HACD parameters."""
    h = hashlib.sha256(CACHE_FORMAT.encode())
    for a in (np.ascontiguousarray(vertices, dtype="<f8"), np.ascontiguousarray(faces, dtype="<i8")):
        h.update(str(a.shape).encode())
        h.update(a.tobytes())
    h.update(json.dumps(asdict(params), sort_keys=True).encode())
    return h.hexdigest()


def write_obj(path: Path, vertices: np.ndarray, faces: np.ndarray) -> None:
    """A minimal Wavefront OBJ with round-trip-exact coordinates."""
    lines = [f"v {x!r} {y!r} {z!r}" for x, y, z in np.asarray(vertices, dtype=np.float64).tolist()]
    lines += [f"f {a + 1} {b + 1} {c + 1}" for a, b, c in np.asarray(faces, dtype=np.int64).tolist()]
    path.write_text("\n".join(lines) + "\n")


def count_hulls(path: Path) -> int:
    """Hulls in a V-HACD OBJ: its ``o`` groups that have at least one vertex and face."""
    hulls, v, f = 0, 0, 0
    for line in path.read_text().splitlines():
        if line.startswith("o "):
            hulls += v > 0 and f > 0
            v = f = 0
        elif line.startswith("v "):
            v += 1
        elif line.startswith("f "):
            f += 1
    return hulls + (v > 0 and f > 0)


def _run_vhacd(vertices: np.ndarray, faces: np.ndarray, params: VhacdParams, dst: Path) -> None:
    with tempfile.TemporaryDirectory(prefix="graingrasp-vhacd-") as tmp:
        src, out, log = Path(tmp, "in.obj"), Path(tmp, "out.obj"), Path(tmp, "log.txt")
        write_obj(src, vertices, faces)
        arg = json.dumps({"src": str(src), "dst": str(out), "log": str(log), "params": params.as_pybullet_kwargs()})
        try:
            r = subprocess.run(
                [sys.executable, "-c", _CHILD, arg],
                stdout=subprocess.DEVNULL,
                stderr=subprocess.PIPE,
                timeout=VHACD_TIMEOUT_S,
                check=False,
            )
        except subprocess.TimeoutExpired:
            raise ConvexDecompositionError(f"V-HACD took longer than {VHACD_TIMEOUT_S:.0f} s") from None
        if r.returncode != 0:
            err = r.stderr.decode(errors="replace").strip().splitlines()
            if any("No module named 'pybullet'" in line for line in err):
                raise ModuleNotFoundError("the simulation metric needs pybullet: pip install pybullet")
            raise ConvexDecompositionError(f"V-HACD exited with status {r.returncode}: {err[-1] if err else ''}")
        if not out.exists() or count_hulls(out) == 0:
            raise ConvexDecompositionError("V-HACD produced no convex hull (is the object a closed solid?)")
        # Same directory as the destination, so the final rename is atomic.
        fd, part = tempfile.mkstemp(dir=dst.parent, prefix=dst.name + ".", suffix=".part")
        try:
            with os.fdopen(fd, "wb") as fh:
                fh.write(out.read_bytes())
            os.replace(part, dst)
        except BaseException:
            Path(part).unlink(missing_ok=True)
            raise


def convex_decomposition(
    vertices: np.ndarray, faces: np.ndarray, params: VhacdParams, cache_dir: Path
) -> Decomposition:
    """Decompose a mesh into convex hulls, reusing ``cache_dir/<key>.obj`` when present.

    vertices: (V, 3) float64 metres, in the frame the hulls should have (the simulation passes the
    object centred on its vertex mean); faces: (F, 3) int64. Callers that want no cache pass a
    temporary directory and keep it while the returned path is in use.
    """
    key = decomposition_key(vertices, faces, params)
    cache_dir = Path(cache_dir)
    dst = cache_dir / f"{key}.obj"
    if dst.exists():
        hulls = count_hulls(dst)
        if hulls > 0:  # an empty file (a full disk, say) is recomputed
            return Decomposition(dst, hulls, key, True)
    cache_dir.mkdir(parents=True, exist_ok=True)
    _run_vhacd(vertices, faces, params, dst)
    return Decomposition(dst, count_hulls(dst), key, False)
