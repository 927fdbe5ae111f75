"""Pictures of per-fingertip contact maps (matplotlib, headless): the cloud in grey, each finger's
points in the paper's finger colour (thumb red, index green, middle blue, ring yellow, pinky
magenta)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from ..hand.render import FINGER_COLORS
from ..hand.topology import FINGERS

NONE_COLOR = (0.8, 0.8, 0.8)


def render_contact_maps(
    path: str | Path,
    rows: Sequence[tuple[np.ndarray, np.ndarray, str]],
    column_titles: Sequence[str] | None = None,
    panel_size: float = 3.0,
) -> Path:
    """One row per cloud, one panel per map.

    rows: (points (N, 3), maps (S, N) int classes 0..5, row title); every row has the same S.
    column_titles: S titles over the first row (default "map 1".."map S"). Writes a PNG.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    colors = np.array([NONE_COLOR, *[FINGER_COLORS[f] for f in FINGERS]])
    n_cols = len(rows[0][1])
    titles = list(column_titles) if column_titles is not None else [f"map {i + 1}" for i in range(n_cols)]
    fig = plt.figure(figsize=(panel_size * n_cols, panel_size * len(rows)))
    for r, (pts, maps, row_title) in enumerate(rows):
        for i, lab in enumerate(maps):
            ax = fig.add_subplot(len(rows), n_cols, r * n_cols + i + 1, projection="3d")
            order = np.argsort(lab > 0, kind="stable")  # contacts drawn last, on top
            ax.scatter(*pts[order].T, c=colors[lab[order]], s=np.where(lab[order] > 0, 6, 1), depthshade=False)
            ax.set_box_aspect(np.ptp(pts, axis=0))
            ax.set_axis_off()
            ax.set_title(titles[i] if r == 0 else "", fontsize=9)
            if i == 0:
                ax.text2D(0.0, 0.5, row_title, transform=ax.transAxes, rotation=90, va="center", fontsize=8)
    fig.tight_layout()
    out = Path(path)
    fig.savefig(out, dpi=90)
    plt.close(fig)
    return out
