"""Statistical outlier removal for object clouds: stray depth-sensor returns, specks of clutter.

A point is an outlier when its mean distance to its k nearest neighbours is far beyond what the
cloud's own spacing is. "Far" is robust: the median of those distances plus ``mads`` scaled median
absolute deviations, and at least ``min_ratio`` times the median, so a clean cloud sampled from a
surface (whose spacing varies by a factor of two or three at most) loses nothing.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

#: Neighbours each point is judged by.
K_NEIGHBOURS = 8
#: How far above the median spacing, in scaled MADs, a point must lie to be dropped.
MADS = 6.0
#: And at least this many times the median spacing.
MIN_RATIO = 3.0


def outlier_mask(
    points: np.ndarray, k: int = K_NEIGHBOURS, mads: float = MADS, min_ratio: float = MIN_RATIO
) -> np.ndarray:
    """points: (N, 3) any units -> (N,) bool, True for an outlier. A cloud of k points or fewer
    keeps everything."""
    p = np.asarray(points, dtype=np.float64)
    if len(p) <= k:
        return np.zeros(len(p), dtype=bool)
    d, _ = cKDTree(p).query(p, k=k + 1)  # the first neighbour is the point itself
    spacing = d[:, 1:].mean(1)
    med = float(np.median(spacing))
    mad = 1.4826 * float(np.median(np.abs(spacing - med)))
    return spacing > max(med + mads * mad, min_ratio * med)
