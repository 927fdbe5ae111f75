"""A geometric contact-map proposer: plausible per-finger contact maps from the object alone.

Used to make training data before any network exists, and as a fallback. The thumb opposes the
four fingers across one principal axis of the cloud (the narrowest one a hand can span, at least
2 cm so that plates are held across their width, not their thickness); the fingers line up along
the longest remaining axis at an adult's finger spacing, squeezed to fit the object; each contact
is the outermost surface point in a thin tube through its target, and each finger gets the patch
of points nearest its contact. A seed varies the axis when several fit, the side the thumb is on,
and the patch positions.

That is one rule. For training data with more than one kind of grasp, a :class:`GraspStyle`
changes the layout: which axis the thumb opposes across (any that fits, not only the narrowest),
where the thumb sits along the finger line, how far the fingertips wrap around the object from
straight across (a pinch) towards a power grasp's curled fingers, the finger spacing, and where
along the object the hand holds it (the middle or near an end). :func:`random_style` draws one.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np
from scipy.spatial import cKDTree

from ..errors import InputError
from .annotate import scaled_k

FINGER_SPACING_M = 0.019
MAX_APERTURE_M = 0.095
MIN_OPPOSITION_M = 0.02
PATCH_PER_3000 = 60
TUBE_RADIUS_M = 0.008


@dataclass(frozen=True)
class GraspStyle:
    """A layout of the fingers. axis_rank: the opposition axis among those that fit the hand,
    narrowest first (clipped to the last that fits); thumb_offset: the thumb's place along the
    finger line in finger spacings (1.5 opposite the index, 1.0 between index and middle as in
    the plain rule, 0.5 opposite the middle, 0 opposite the middle-ring gap); wrap_deg: how far
    the four fingertips' contacts turn about the finger line from straight opposite the thumb,
    signed by the side they turn to (0: across, a pinch; 40-70: curled round, a power grasp);
    spacing_scale: finger spacing relative to an adult's; reach: where along the finger line the
    hand holds, -1..1 of the room left at either end (0: the middle)."""

    axis_rank: int = 0
    thumb_offset: float = 1.0
    wrap_deg: float = 0.0
    spacing_scale: float = 1.0
    reach: float = 0.0

    def to_dict(self) -> dict:
        return asdict(self)


def random_style(rng: np.random.Generator) -> GraspStyle:
    """A style for one training attempt: about a third pinches, the rest wrap by 20-70 degrees."""
    return GraspStyle(
        axis_rank=int(rng.choice(3, p=[0.5, 0.3, 0.2])),
        thumb_offset=float(rng.choice([1.5, 1.0, 0.5, 0.0])),
        wrap_deg=0.0 if rng.random() < 0.35 else float(rng.choice([-1, 1]) * rng.uniform(20, 70)),
        spacing_scale=float(rng.uniform(0.8, 1.15)),
        reach=float(rng.uniform(-0.8, 0.8)),
    )


def propose_contacts(
    points: np.ndarray, seed: int = 0, patch_k: int | None = None, style: GraspStyle | None = None
) -> np.ndarray:
    """points: (N, 3) metres, any frame -> (N,) int64 labels (0 none, 1 thumb .. 5 pinky).

    Every finger gets a non-empty patch. style: None for the plain rule, else its layout (the
    seed still draws the thumb's side and small jitter).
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
    if fits and style is not None:
        o_i = sorted(fits, key=lambda i: extent[i])[min(style.axis_rank, len(fits) - 1)]
    elif fits:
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
    style = style or GraspStyle()
    spacing *= style.spacing_scale
    # Shift along the finger line by `reach` of the room the four fingers leave at that end.
    room = max(0.0, 0.5 * np.ptp(ps) - 1.5 * spacing)
    s_mid = (
        float(np.clip(s_mid + style.reach * room, ps.min() + 1.5 * spacing, ps.max() - 1.5 * spacing))
        if style.reach
        else s_mid
    )
    # thumb, index, middle, ring, pinky: (side along o, offset along s in spacings)
    layout = [(+1, style.thumb_offset), (-1, 1.5), (-1, 0.5), (-1, -0.5), (-1, -1.5)]
    wrap = np.radians(style.wrap_deg)
    centres = []
    for side, k in layout:
        s_t = s_mid + k * spacing
        if side < 0 and wrap:
            # The contact is the outermost point along a direction turned from -o towards q, in a
            # tube along that direction through the finger line.
            d = -np.cos(wrap) * o + np.sin(wrap) * q
            off = x - (s_t * s + q_mid * q)
            along = off @ d
            r2 = (off * off).sum(1) - along**2
            height = along
        else:
            r2 = (ps - s_t) ** 2 + (pq - q_mid) ** 2
            height = side * po
        tube = r2 < TUBE_RADIUS_M**2
        if not tube.any():
            tube = np.zeros(len(x), dtype=bool)
            tube[np.argmin(r2)] = True
        cand = np.flatnonzero(tube)
        centres.append(cand[np.argmax(height[cand])])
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
        if np.any(labels == label):
            continue
        # Squeezed out by a neighbour's patch (on a small object several centres coincide): take
        # the point nearest its centre that no other finger needs as its last one.
        counts = np.bincount(labels, minlength=6)
        order = np.argsort(np.square(pts - pts[ci]).sum(1), kind="stable")
        free = order[(labels[order] == 0) | (counts[labels[order]] > 1)]
        labels[free[0]] = label
    return labels
