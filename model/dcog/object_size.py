"""Whether an object's size suits a human hand: a note at the edges of its range, an error past them.

Sizes are the cloud's extents along its principal axes, in metres: length (largest), width and
thickness (smallest). A right hand of MANO's size pinches objects down to about 1.5 cm between
two fingertip pads and spans about 35 cm at most, thumb tip to little finger tip; a sheet or a
wire thinner than about 3 mm offers its fingertips only an edge. Outside those ranges DCoG still
runs (a 1 m box is grasped at an edge or corner, an 8 mm bead between two pads), but the result
says why it may not hold. Under 5 mm there is nothing two fingertips can close on, and the cloud
is refused.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InputError

#: Below this length no grasp is attempted.
MIN_GRASPABLE_M = 0.005
#: The smallest object two fingertip pads pinch well.
PINCH_MIN_M = 0.015
#: The largest span of the hand, thumb tip to little finger tip.
SPAN_MAX_M = 0.35
#: Thinner than this, a flat or linear object offers only an edge.
THIN_M = 0.003


@dataclass(frozen=True)
class ObjectSize:
    """Extents along the principal axes, metres: length >= width >= thickness."""

    length_m: float
    width_m: float
    thickness_m: float


def object_size(points_m: np.ndarray) -> ObjectSize:
    """points_m: (N, 3) metres, any frame -> the extents along its principal axes."""
    c = np.asarray(points_m, dtype=np.float64)
    c = c - c.mean(0)
    _, _, vt = np.linalg.svd(c, full_matrices=False)
    length, width, thickness = np.ptp(c @ vt.T, axis=0)
    return ObjectSize(float(length), float(width), float(thickness))


def _cm(x: float) -> str:
    if x >= 1.0:
        return f"{x:.2g} m"
    return f"{x * 100:.1f} cm" if x < 0.1 else f"{x * 100:.0f} cm"


def size_notes(size: ObjectSize) -> list[str]:
    """What the result should say about a size at the edge of a hand's range (empty: none).
    Raises InputError for an object under MIN_GRASPABLE_M."""
    if size.length_m < MIN_GRASPABLE_M:
        raise InputError(
            f"the object is {size.length_m * 1000:.2g} mm across: too small for two fingertips to close on "
            f"(at least {MIN_GRASPABLE_M * 1000:.0f} mm; check the units)",
            field="points",
        )
    notes = []
    if size.length_m < PINCH_MIN_M:
        notes.append(
            f"the object is {_cm(size.length_m)} across: smaller than a fingertip pinch (about "
            f"{_cm(PINCH_MIN_M)}); the grasp is a pinch between pads at best and may not hold"
        )
    elif size.length_m > SPAN_MAX_M:
        notes.append(
            f"the object is {_cm(size.length_m)} across: larger than a hand spans (about {_cm(SPAN_MAX_M)}); "
            "the hand holds one part of it (an edge, a corner, a rim), and a heavy object of that size "
            "needs two hands"
        )
    if size.length_m >= PINCH_MIN_M and size.width_m < THIN_M:
        notes.append(
            f"the object is nearly a line ({_cm(size.width_m)} wide, {_cm(size.length_m)} long): a wire or "
            "rod that thin gives fingertips no faces to press on, only a wrap around it"
        )
    elif size.length_m >= PINCH_MIN_M and size.thickness_m < THIN_M:
        notes.append(
            f"the object is flat ({_cm(size.thickness_m)} thick, {_cm(size.length_m)} x {_cm(size.width_m)}): "
            "fingers can only pinch its edge; lying on a table it cannot be grasped from above"
        )
    return notes
