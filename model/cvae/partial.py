"""Partial-view augmentation: training examples as one camera would have seen them.

At inference a one-sided cloud with a camera is completed by central symmetry
(:func:`model.dcog.occlusion.mirror_completion`) before the CVAE reads it. To learn maps for such
clouds, a whole training cloud is turned into the same thing: the points a random camera sees
(hidden-point removal on the cloud itself), 1-2 mm of depth noise along each ray, a few stray
points, then the mirrored back. Seen points keep their labels; a mirrored point takes the label
of the nearest true surface point when one lies within ``LABEL_RADIUS_M`` (else none); strays are
none. Frames and units: metres, the example's frame.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from ..dcog.occlusion import mirror_completion
from ..errors import InputError
from ..objects.views import stray_points, visible_mask

#: A mirrored point within this of a labelled true point takes its label.
LABEL_RADIUS_M = 0.005
NOISE_M = (0.001, 0.002)
STRAY_FRACTION = (0.0, 0.03)
#: The camera's distance, in bounding radii of the cloud.
DISTANCE = (3.0, 6.0)


def partial_example(points: np.ndarray, labels: np.ndarray, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """points: (N, 3) a whole cloud; labels: (N,) -> (M, 3) float32 a completed one-sided view of
    it, (M,) int64 its labels."""
    p = np.asarray(points, dtype=np.float64)
    lo, hi = p.min(0), p.max(0)
    d = rng.normal(size=3)
    cam = (lo + hi) / 2 + d / np.linalg.norm(d) * np.linalg.norm(hi - lo) / 2 * rng.uniform(*DISTANCE)
    seen = visible_mask(p, cam)
    vis, lab = p[seen], np.asarray(labels)[seen]
    ray = (vis - cam) / np.linalg.norm(vis - cam, axis=1, keepdims=True)
    vis = vis + ray * rng.normal(0.0, rng.uniform(*NOISE_M), size=(len(vis), 1))
    k = int(round(rng.uniform(*STRAY_FRACTION) * len(vis)))
    strays = stray_points(lo, hi, k, rng)
    try:
        back = mirror_completion(vis, cam)
    except InputError:  # a degenerate view (a sliver of points): keep what was seen
        back = np.zeros((0, 3))
    dist, idx = cKDTree(p).query(back) if len(back) else (np.zeros(0), np.zeros(0, dtype=int))
    back_lab = np.where(dist <= LABEL_RADIUS_M, np.asarray(labels)[idx], 0)
    pts = np.concatenate([vis, strays, back]).astype(np.float32)
    out = np.concatenate([lab, np.zeros(k, dtype=np.int64), back_lab]).astype(np.int64)
    return pts, out
