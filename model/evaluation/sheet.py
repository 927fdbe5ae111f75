"""A contact sheet of grasps: many hands on their objects, two views each, with a verdict per tile.

Numbers say how often; a sheet says what. Each benchmark run draws a random sample of its grasps
(:func:`sheet_sample`: seeded, never chosen by outcome) onto one PNG so that a person can check
by eye that "natural" means what it says.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..geometry.mesh import face_normals
from ..hand.render import frame_axes

#: Faces drawn per object at most; a bigger mesh draws a uniform subset.
MAX_OBJECT_FACES = 10000
#: The two views of every tile: (elevation, azimuth) in degrees, about the grasp's own axes.
VIEWS = ((20.0, -60.0), (20.0, 120.0))
HAND_COLOUR = (0.93, 0.78, 0.66)
OBJECT_COLOUR = (0.50, 0.65, 0.90)


@dataclass(frozen=True)
class SheetTile:
    """One grasp to draw. hand_vertices: (V, 3); hand_faces: (F, 3); object_vertices: (V', 3);
    object_faces: (F', 3), one frame and unit; title: first line (what and which case); verdict:
    second line; good: colours the verdict green, else red."""

    hand_vertices: np.ndarray
    hand_faces: np.ndarray
    object_vertices: np.ndarray
    object_faces: np.ndarray
    title: str
    verdict: str
    good: bool


def sheet_sample(count: int, total: int, seed: int = 0) -> list[int]:
    """``count`` indices of ``total`` items drawn at random without replacement (all when fewer),
    in ascending order: which grasps a sheet shows, decided before anyone sees an outcome."""
    rng = np.random.default_rng([seed, 24_024])
    return sorted(rng.choice(total, size=min(count, total), replace=False).tolist())


def _draw(ax, tile: SheetTile, elev: float, azim: float) -> None:
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    of = np.asarray(tile.object_faces)
    if len(of) > MAX_OBJECT_FACES:
        of = of[np.random.default_rng(0).choice(len(of), MAX_OBJECT_FACES, replace=False)]
    parts = [
        (np.asarray(tile.object_vertices, dtype=np.float64), of, OBJECT_COLOUR),
        (np.asarray(tile.hand_vertices, dtype=np.float64), np.asarray(tile.hand_faces), HAND_COLOUR),
    ]
    e, a = np.deg2rad(elev), np.deg2rad(azim)
    eye = np.array([np.cos(e) * np.cos(a), np.cos(e) * np.sin(a), np.sin(e)])
    tris, cols = [], []
    for v, f, c in parts:
        shade = 0.3 + 0.7 * np.clip(np.abs(face_normals(v, f) @ eye), 0, 1)
        tris.append(v[f])
        cols.append(np.clip(np.asarray(c)[None] * shade[:, None], 0, 1))
    ax.add_collection3d(Poly3DCollection(np.concatenate(tris), facecolors=np.concatenate(cols), edgecolors="none"))
    frame_axes(ax, np.concatenate([parts[0][0][np.unique(of)], parts[1][0]]), elev, azim)


def render_sheet(tiles: Sequence[SheetTile], path: str | Path, columns: int = 4, title: str | None = None) -> Path:
    """Draw the tiles, ``columns`` grasps a row, each as its two :data:`VIEWS` side by side; PNG."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = max(1, -(-len(tiles) // columns))
    fig = plt.figure(figsize=(columns * 4.4, rows * 2.6))
    for i, tile in enumerate(tiles):
        r, c = divmod(i, columns)
        for k, (elev, azim) in enumerate(VIEWS):
            ax = fig.add_subplot(rows, 2 * columns, r * 2 * columns + 2 * c + k + 1, projection="3d")
            _draw(ax, tile, elev, azim)
            if k == 0:
                ax.text2D(0.0, 1.02, tile.title, transform=ax.transAxes, fontsize=7)
                ax.text2D(
                    0.0, 0.94, tile.verdict, transform=ax.transAxes, fontsize=7,
                    color="tab:green" if tile.good else "tab:red",
                )  # fmt: skip
    if title:
        fig.suptitle(title, fontsize=10)
    fig.subplots_adjust(left=0.01, right=0.99, bottom=0.01, top=0.95 if title else 0.98, wspace=0.02, hspace=0.15)
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=90)
    plt.close(fig)
    return out
