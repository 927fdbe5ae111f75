"""Taking off the back-depth network's median error where it is biased.

On objects it was not trained on, the network answers a little deep near a view's outline and
short in its middle, where the object is thickest (bench/results/back_margin_v1). A grasp closed
round a back that runs short puts its fingertips into the real object's sides. The calibration
measures the network's median error in each radial band of a view
(:func:`~model.completion.features.radial_bands`) on views of validation objects, made as the
training views are (:func:`model.data.engine.posed_object`, :func:`model.data.engine.attempt_view`,
a clean camera), with the truth ray-cast on the mesh; the weights file then carries the negated
medians as :attr:`LearnedCompletion.band_shift`.

Units: errors and shifts in the view's RMS radius (what the network answers in), so one shift
serves every object size.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from .features import BANDS, radial_bands, view_scale
from .weights import LearnedCompletion

#: Rays measured per view (a fixed random subset of its points).
RAYS = 300
#: Shifts are kept to this many decimals of an RMS radius (a thousandth: 0.04 mm on a 4 cm object).
DECIMALS = 3


@dataclass(frozen=True)
class Calibration:
    """errors: (3,) the median signed error (guessed minus true exit depth) in each band, RMS radii;
    rays: (3,) how many rays each median is over; views: how many views; shift: the negated
    errors, rounded (what a weights file carries)."""

    errors: tuple[float, float, float]
    rays: tuple[int, int, int]
    views: int

    @property
    def shift(self) -> tuple[float, float, float]:
        return tuple(round(-e, DECIMALS) + 0.0 for e in self.errors)

    def to_dict(self) -> dict:
        return {
            "bands": list(BANDS),
            "errors": list(self.errors),
            "rays": list(self.rays),
            "views": self.views,
            "shift": list(self.shift),
        }


def validation_views(object_ids: Sequence[str], seed: int = 0, points: int = 3000) -> Iterator[tuple]:
    """(object_id, mesh, seen (N, 3), camera (3,)) per object, metres: the object posed as a data
    engine attempt with its first view seed is, seen by the first of that seed's and the next one's
    cameras to give a clean view (no depth noise, no strays); an object whose two are both noisy
    is left out."""
    from ..data.engine import attempt_view, posed_object
    from ..pipeline import kept_points
    from .dataset import view_seed

    for object_id in object_ids:
        first = view_seed(object_id, 0, seed)
        mesh, _, _, _ = posed_object(object_id, first, points)
        for s in (first, view_seed(object_id, 1, seed)):
            v, noisy = attempt_view(mesh, s, points)
            if not noisy:
                kept, _ = kept_points(v.points, "m")
                yield object_id, mesh, v.points[kept], v.camera
                break


def calibrate(
    guess: LearnedCompletion,
    views: Sequence[tuple] | Iterator[tuple],
    progress: Callable[[int], None] | None = None,
) -> Calibration:
    """The guess's median error per band over ``views`` ((object_id, mesh, seen, camera) as
    :func:`validation_views` gives), on RAYS seeded rays per view; rays that miss the mesh are left
    out. Raises InputError when a band gets no ray."""
    from ..dcog.occlusion import camera_frame
    from ..objects.views import exit_distances

    errors: list[list[np.ndarray]] = [[] for _ in BANDS]
    n = 0
    for _, mesh, seen, camera in views:
        _, q = camera_frame(seen, camera)
        scale = view_scale(q)
        pick = np.random.default_rng(0).choice(len(seen), size=min(RAYS, len(seen)), replace=False)
        far = exit_distances(mesh, camera, seen[pick])
        e = (guess.back_depths(q)[pick] - far) / scale
        band = radial_bands(q)[pick]
        ok = np.isfinite(e)
        for b in range(len(BANDS)):
            errors[b].append(e[ok & (band == b)])
        n += 1
        if progress:
            progress(n)
    per_band = [np.concatenate(e) if e else np.zeros(0) for e in errors]
    if any(len(e) == 0 for e in per_band):
        raise InputError(f"{n} views gave no ray in some band: calibrate on more views", "views")
    return Calibration(tuple(float(np.median(e)) for e in per_band), tuple(int(len(e)) for e in per_band), n)
