"""How different several grasps of one object are: their contact maps and their fingertips.

GrainGrasp samples z ~ N(0, I) to get several maps from one cloud, and so several grasps. These
pure functions put a number on it: the label disagreement between maps and the mean pairwise
distance between fingertip positions of the grasps.
"""

from __future__ import annotations

from itertools import combinations

import numpy as np

from ..errors import InputError


def map_disagreement(labels: np.ndarray) -> float:
    """Mean over map pairs of the fraction of points labelled differently, among the points that
    either map puts in contact. labels: (S, N) ints, S >= 2. 0: identical maps; 1: no shared contact."""
    lab = np.asarray(labels)
    if lab.ndim != 2 or len(lab) < 2:
        raise InputError(f"labels must be (S >= 2, N), got {lab.shape}", "labels")
    vals = []
    for a, b in combinations(range(len(lab)), 2):
        touched = (lab[a] > 0) | (lab[b] > 0)
        vals.append(float(np.mean(lab[a][touched] != lab[b][touched])) if touched.any() else 0.0)
    return float(np.mean(vals))


def tip_spread(tips: np.ndarray) -> float:
    """Mean over grasp pairs of the mean over fingers of the distance between the same fingertip,
    in the units of ``tips``: (S, 5, 3), S >= 2 (thumb .. pinky tip positions)."""
    t = np.asarray(tips, dtype=np.float64)
    if t.ndim != 3 or len(t) < 2 or t.shape[2] != 3:
        raise InputError(f"tips must be (S >= 2, F, 3), got {t.shape}", "tips")
    return float(np.mean([np.linalg.norm(t[a] - t[b], axis=1).mean() for a, b in combinations(range(len(t)), 2)]))
