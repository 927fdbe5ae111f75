"""Validation and normalisation of what DCoG is given: an object cloud and a per-point contact map.

Frames and units: the caller's cloud is in any frame and in ``units`` (m, cm or mm). Internally
DCoG works in metres in a frame translated so the cloud's centroid is the origin (rotation is left
as it is: DCoG's parameterisation is rotation-equivariant). :class:`ObjectFrame` maps results
back.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from ..geometry.outliers import outlier_mask
from ..hand.topology import FINGERS

UNIT_SCALE = {"m": 1.0, "cm": 0.01, "mm": 0.001}
MIN_POINTS = 64
MAX_POINTS = 200_000


@dataclass(frozen=True)
class ObjectFrame:
    """x_internal = scale * x_caller - centroid_m. scale: metres per caller unit."""

    units: str
    scale: float
    centroid_m: np.ndarray  # (3,) metres, in the caller's axes

    def to_caller(self, x_m: np.ndarray) -> np.ndarray:
        """(..., 3) internal metres -> caller frame and units."""
        return (np.asarray(x_m) + self.centroid_m) / self.scale


def unit_scale(units: str) -> float:
    if units not in UNIT_SCALE:
        raise InputError(f"units must be one of m, cm, mm; got {units!r}", field="units")
    return UNIT_SCALE[units]


def validate_cloud(points: np.ndarray, units: str = "m") -> tuple[np.ndarray, ObjectFrame]:
    """Check an object cloud and move it to the internal frame.

    points: (N, 3) in ``units``. Returns (N, 3) float64 metres centred at the origin and the frame.
    Raises InputError for non-finite values, fewer than 64 or more than 200,000 points, and
    degenerate clouds (one spot or one line).
    """
    scale = unit_scale(units)
    try:
        p = np.asarray(points, dtype=np.float64)
    except (TypeError, ValueError):
        raise InputError("points must be a numeric (N, 3) array", field="points") from None
    if p.ndim != 2 or p.shape[1] != 3:
        raise InputError(f"points must have shape (N, 3), got {p.shape}", field="points")
    if not np.all(np.isfinite(p)):
        bad = int((~np.isfinite(p)).any(1).sum())
        raise InputError(f"points contain NaN or Inf ({bad} of {len(p)} rows)", field="points")
    if len(p) < MIN_POINTS:
        raise InputError(f"points has {len(p)} rows; at least {MIN_POINTS} are needed", field="points")
    if len(p) > MAX_POINTS:
        raise InputError(f"points has {len(p)} rows; at most {MAX_POINTS} are accepted", field="points")
    pm = p * scale
    centroid = pm.mean(0)
    c = pm - centroid
    sv = np.linalg.svd(c, compute_uv=False) / np.sqrt(len(c))  # RMS extent along principal axes
    if sv[0] < 1e-4:
        raise InputError(
            f"points are degenerate: all within {sv[0] * 1e3:.2g} mm of one spot (check the units)", field="points"
        )
    if sv[1] < 1e-3 * sv[0] or sv[1] < 1e-5:
        raise InputError("points are degenerate: they lie on one line", field="points")
    extent = np.ptp(c, axis=0).max()
    if extent > 2.0:
        raise InputError(
            f"object is {extent:.3g} m across; a hand grasps objects under 2 m (are the units right?)",
            field="units",
        )
    return c, ObjectFrame(units=units, scale=scale, centroid_m=centroid)


def validate_contact_map(labels: np.ndarray, num_points: int, finger_weights: tuple[float, ...]) -> np.ndarray:
    """Check per-point labels (0 none, 1 thumb ... 5 pinky) against the cloud and the finger weights.

    Returns (N,) int64. A finger whose weight is non-zero must have at least one point.
    """
    try:
        lab = np.asarray(labels)
    except (TypeError, ValueError):
        raise InputError("contact_map must be an integer array", field="contact_map") from None
    if lab.ndim != 1:
        raise InputError(f"contact_map must be one label per point, got shape {lab.shape}", field="contact_map")
    if len(lab) != num_points:
        raise InputError(
            f"contact_map has {len(lab)} labels but the cloud has {num_points} points", field="contact_map"
        )
    if lab.dtype.kind == "f":
        if not np.all(np.isfinite(lab)) or not np.all(lab == np.round(lab)):
            raise InputError("contact_map labels must be integers 0..5", field="contact_map")
    elif lab.dtype.kind not in "iu":
        raise InputError(f"contact_map labels must be integers 0..5, got dtype {lab.dtype}", field="contact_map")
    lab = lab.astype(np.int64)
    if lab.min() < 0 or lab.max() > 5:
        raise InputError(f"contact_map labels must be in 0..5, got {lab.min()}..{lab.max()}", field="contact_map")
    counts = np.bincount(lab, minlength=6)
    missing = [f for c, f in enumerate(FINGERS, start=1) if counts[c] == 0 and finger_weights[c - 1] > 0]
    if missing:
        raise InputError(
            f"contact_map has no points for {', '.join(missing)} while its finger weight is non-zero "
            "(set that finger's weight to 0 or supply contacts)",
            field="contact_map",
        )
    return lab


def kept_points(points: np.ndarray, units: str, remove_outliers: bool = True) -> tuple[np.ndarray, list[str]]:
    """(N,) bool, the points a cloud is grasped on (all but its statistical outliers, or all), and a
    note when some are dropped. Raises the cloud checks' InputError first."""
    validate_cloud(points, units)
    p = np.asarray(points, dtype=np.float64)
    if not remove_outliers:
        return np.ones(len(p), dtype=bool), []
    out = outlier_mask(p)
    if not out.any():
        return ~out, []
    return ~out, [f"{int(out.sum())} of {len(p)} points were dropped as outliers (far from every other point)"]
