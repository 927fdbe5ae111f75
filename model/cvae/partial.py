"""Partial-view augmentation: training examples as one camera would have seen them.

At inference the map of a one-sided cloud is drawn on the points the camera saw and their guessed
back (:func:`model.dcog.occlusion.ray_completion`, :meth:`model.pipeline.GraspPipeline.run`). To
learn maps for such clouds, a whole training cloud is turned into the same thing: the points a
random camera sees (hidden-point removal on the cloud itself), 1-2 mm of depth noise along each
ray, a few stray points, and the back guessed from them. Seen points keep their labels, strays
are none, and a back point takes the label of the whole cloud's nearest point when that lies
within BACK_LABEL_M (a guess far off the true surface touches nothing). Frames and units: metres,
the example's frame.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from ..dcog.occlusion import ray_completion
from ..objects.views import SENSOR_NOISE_M, SENSOR_STRAY_FRACTION, stray_points, visible_mask

NOISE_M = SENSOR_NOISE_M
STRAY_FRACTION = (0.0, SENSOR_STRAY_FRACTION)
#: The camera's distance, in bounding radii of the cloud.
DISTANCE = (3.0, 6.0)
#: A guessed back point this close to the whole cloud takes its nearest point's label.
BACK_LABEL_M = 0.005


def partial_example(points: np.ndarray, labels: np.ndarray, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """points: (N, 3) a whole cloud; labels: (N,) -> (M, 3) float32 a one-sided view of it with
    depth noise and strays, then its guessed back (M = 2 x seen and strays), (M,) int64 their
    labels."""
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
    front = np.concatenate([vis, strays])
    back = ray_completion(front, cam)
    gap, near = cKDTree(p).query(back)
    back_lab = np.where(gap < BACK_LABEL_M, np.asarray(labels)[near], 0)
    pts = np.concatenate([front, back]).astype(np.float32)
    out = np.concatenate([lab, np.zeros(k, dtype=np.int64), back_lab]).astype(np.int64)
    return pts, out
