"""Pictures of hand meshes (matplotlib, headless): a person looks at these, not at numbers."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..geometry.mesh import face_normals
from .topology import FINGERS

#: The paper's finger colours: thumb red, index green, middle blue, ring yellow, pinky magenta.
FINGER_COLORS = {
    "thumb": (0.90, 0.15, 0.15),
    "index": (0.15, 0.70, 0.20),
    "middle": (0.15, 0.35, 0.90),
    "ring": (0.95, 0.85, 0.10),
    "pinky": (0.85, 0.20, 0.85),
}
SKIN = (0.93, 0.80, 0.70)


def region_vertex_colors(num_vertices: int, tips: dict, fingers: dict, light: float = 0.55) -> np.ndarray:
    """(V, 3) RGB: finger regions in a pale version of the finger colour, tips in the full colour."""
    col = np.tile(np.asarray(SKIN), (num_vertices, 1))
    for f in FINGERS:
        c = np.asarray(FINGER_COLORS[f])
        col[fingers[f]] = light * np.asarray(SKIN) + (1 - light) * c
        col[tips[f]] = c
    return col


def frame_axes(ax, points: np.ndarray, elev: float, azim: float) -> None:
    """Fit a 3D axes to (N, 3) points with equal scales on all three axes, look from (elev, azim)
    degrees, and hide the axes."""
    lo, hi = points.min(0), points.max(0)
    ctr, half = (lo + hi) / 2, (hi - lo).max() / 2
    for k, setter in enumerate((ax.set_xlim, ax.set_ylim, ax.set_zlim)):
        setter(ctr[k] - half, ctr[k] + half)
    ax.set_box_aspect((1, 1, 1))
    ax.view_init(elev, azim)
    ax.set_axis_off()


def render_mesh(
    path: str | Path,
    vertices: np.ndarray,
    faces: np.ndarray,
    vertex_colors: np.ndarray | None = None,
    views: tuple[tuple[float, float, str], ...] = ((90, -90, "dorsal"), (-90, -90, "palmar"), (0, -90, "side")),
    title: str | None = None,
    points: np.ndarray | None = None,
) -> Path:
    """Render a triangle mesh from several views into one PNG.

    vertices: (V, 3) any units; faces: (F, 3); vertex_colors: (V, 3) RGB in [0, 1]; views:
    (elevation, azimuth, label) in degrees; points: optional (N, 3) drawn as small dots.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    v = np.asarray(vertices, dtype=np.float64)
    f = np.asarray(faces)
    if vertex_colors is None:
        vertex_colors = np.tile(np.asarray(SKIN), (len(v), 1))
    tri = v[f]
    fn = face_normals(v, f)
    base = vertex_colors[f].mean(1)
    fig = plt.figure(figsize=(5 * len(views), 5))
    for i, (elev, azim, label) in enumerate(views):
        ax = fig.add_subplot(1, len(views), i + 1, projection="3d")
        e, a = np.deg2rad(elev), np.deg2rad(azim)
        eye = np.array([np.cos(e) * np.cos(a), np.cos(e) * np.sin(a), np.sin(e)])
        shade = 0.35 + 0.65 * np.clip(np.abs(fn @ eye), 0, 1)
        coll = Poly3DCollection(tri, facecolors=np.clip(base * shade[:, None], 0, 1), edgecolors="none")
        ax.add_collection3d(coll)
        if points is not None:
            ax.scatter(*np.asarray(points).T, s=2, c="0.3")
        frame_axes(ax, v, elev, azim)
        ax.set_title(label)
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out
