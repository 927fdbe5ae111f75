"""A geometric contact-map proposer: plausible per-finger contact maps from the object alone.

Used to make training data before any network exists, and as a fallback. The thumb opposes the
four fingers across one principal axis of the cloud (the narrowest one a hand can span, at least
2 cm so that plates are held across their width, not their thickness); the fingers line up along
the longest remaining axis at an adult's finger spacing, squeezed to fit the object; each contact
is the outermost surface point in a thin tube through its target, and each finger gets the patch
of points nearest its contact. A seed varies the axis when several fit, the side the thumb is on,
and the patch positions.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from ..errors import InputError
from .annotate import scaled_k

FINGER_SPACING_M = 0.019
MAX_APERTURE_M = 0.095
MIN_OPPOSITION_M = 0.02
PATCH_PER_3000 = 60
TUBE_RADIUS_M = 0.008


def propose_contacts(points: np.ndarray, seed: int = 0, patch_k: int | None = None) -> np.ndarray:
    """points: (N, 3) metres, any frame -> (N,) int64 labels (0 none, 1 thumb .. 5 pinky).

    Every finger gets a non-empty patch.
    """
    pts = np.asarray(points, dtype=np.float64)
    if pts.ndim != 2 or pts.shape[1] != 3 or len(pts) < 10:
        raise InputError(f"points must be (N>=10, 3), got {pts.shape}", field="points")
    rng = np.random.default_rng(seed)
    c = pts.mean(0)
    x = pts - c
    _, _, vt = np.linalg.svd(x, full_matrices=False)
    # SVD signs are arbitrary; fix each axis by the sign of the third moment along it, so that a
    # rotated cloud gets the rotated map.
    proj = x @ vt.T
    signs = np.where((proj**3).sum(0) < 0, -1.0, 1.0)
    axes = vt * signs[:, None]  # rows: principal axes, largest extent first
    proj = proj * signs
    extent = np.ptp(proj, axis=0)
    fits = [i for i in range(3) if MIN_OPPOSITION_M <= extent[i] <= MAX_APERTURE_M]
    if fits:
        # Prefer the narrowest axis that fits, sometimes the next one (diversity).
        fits = sorted(fits, key=lambda i: extent[i])
        o_i = fits[0] if len(fits) == 1 or rng.random() < 0.7 else fits[1]
    else:
        o_i = int(np.argmin(extent))
    s_i = max((i for i in range(3) if i != o_i), key=lambda i: extent[i])
    o, s = axes[o_i] * (1 if rng.random() < 0.5 else -1), axes[s_i]
    q = np.cross(o, s)
    po, ps, pq = x @ o, x @ s, x @ q
    spacing = min(FINGER_SPACING_M, 0.85 * np.ptp(ps) / 3.0) * rng.uniform(0.9, 1.1)
    s_mid = 0.5 * (ps.max() + ps.min()) + rng.uniform(-0.1, 0.1) * np.ptp(ps)
    q_mid = 0.5 * (pq.max() + pq.min()) + rng.uniform(-0.15, 0.15) * np.ptp(pq)
    # thumb, index, middle, ring, pinky: (side along o, offset along s in spacings)
    layout = [(+1, 1.0), (-1, 1.5), (-1, 0.5), (-1, -0.5), (-1, -1.5)]
    centres = []
    for side, k in layout:
        s_t = s_mid + k * spacing
        tube = (ps - s_t) ** 2 + (pq - q_mid) ** 2 < TUBE_RADIUS_M**2
        if not tube.any():
            tube = np.zeros(len(x), dtype=bool)
            tube[np.argmin((ps - s_t) ** 2 + (pq - q_mid) ** 2)] = True
        cand = np.flatnonzero(tube)
        centres.append(cand[np.argmax(side * po[cand])])
    k = patch_k if patch_k is not None else scaled_k(len(pts), PATCH_PER_3000)
    tree = cKDTree(pts)
    best = np.full(len(pts), np.inf)
    labels = np.zeros(len(pts), dtype=np.int64)
    for label, ci in enumerate(centres, start=1):
        d, idx = tree.query(pts[ci], k=min(k, len(pts)))
        win = d < best[idx]
        best[idx[win]] = d[win]
        labels[idx[win]] = label
    for label, ci in enumerate(centres, start=1):
        if not np.any(labels == label):
            labels[ci] = label  # squeezed out by a neighbour's patch: keep at least its centre
    return labels
