"""What size an object must be for one adult hand to grasp it.

The hand the project models is about 18 cm long and 8 cm broad. It closes around objects whose
bounding box is roughly 4-20 cm along its largest side; below about 1 cm along the smallest side
an object is a flake or a needle that only a pinch at the fingernails holds.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class GraspableRange:
    """Bounds on sorted bounding-box extents, in metres."""

    min_largest: float = 0.04
    max_largest: float = 0.20
    min_smallest: float = 0.01

    def contains(self, extents: np.ndarray, tol: float = 0.0) -> bool:
        """Whether (3,) extents in metres (any order) are graspable, with tol metres of slack."""
        e = np.sort(np.asarray(extents, dtype=np.float64))
        return bool(e[0] >= self.min_smallest - tol and self.min_largest - tol <= e[2] <= self.max_largest + tol)


GRASPABLE = GraspableRange()
