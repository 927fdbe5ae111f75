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


def cluster_diversity(keypoints: np.ndarray, k: int = 20, seed: int = 0) -> tuple[float, float]:
    """GraspTTA's diversity measure: k-means with ``k`` clusters over the grasps' joint positions,
    each coordinate whitened (divided by its standard deviation over the grasps) -> (the entropy of
    the cluster histogram in nats, at most log k; the mean distance of a grasp to its cluster's
    centre, in whitened units). keypoints: (G, J, 3), G >= k, in one frame per object (e.g. the
    cloud's centroid at the origin). Higher is more diverse on both."""
    from scipy.cluster.vq import kmeans2

    x = np.asarray(keypoints, dtype=np.float64)
    if x.ndim != 3 or x.shape[2] != 3 or len(x) < k:
        raise InputError(f"keypoints must be (G >= {k}, J, 3), got {x.shape}", "keypoints")
    x = x.reshape(len(x), -1)
    std = x.std(0)
    x = x / np.where(std > 0, std, 1.0)
    centres, assign = kmeans2(x, k, seed=seed, minit="++")
    counts = np.bincount(assign, minlength=k).astype(np.float64)
    p = counts[counts > 0] / len(x)
    entropy = float(-(p * np.log(p)).sum())
    size = float(np.linalg.norm(x - centres[assign], axis=1).mean())
    return entropy, size
