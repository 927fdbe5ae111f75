"""The back of a view from a fitted shape where one explains the view, else from another guess;
and that shape as a solid the hand keeps out of.

A can seen from the side shows its radius and axis; two faces of a box show all three of its
extents. For such views a fitted primitive (:func:`model.geometry.primitive_fit.fit_primitive`)
knows the back far better than a learned guess: for these shapes the near side fixes the far
one. Where no shape explains the view (a mug, a blob, a torus) the guess falls back to
``fallback``, the learned network or the rim sphere. A fitted shape also says where the object
is beyond the seen silhouette, where fingers that wrap round it sink in unnoticed
(:mod:`model.dcog.solid`).
"""

from __future__ import annotations

import numpy as np

from ..dcog.occlusion import MIN_THICKNESS_M, BackGuess, back_depths, camera_frame
from ..errors import InputError
from ..geometry.primitive_fit import Cylinder, Primitive, PrimitiveFit, Sphere, fit_primitive


def shape_words(shape: Primitive) -> str:
    """'a cylinder 52.0 mm across and 150.0 mm long', and so on."""
    if isinstance(shape, Sphere):
        return f"a sphere {2000 * shape.radius:.1f} mm across"
    if isinstance(shape, Cylinder):
        return f"a cylinder {2000 * shape.radius:.1f} mm across and {2000 * shape.half_length:.1f} mm long"
    return "a box of " + " x ".join(f"{2000 * h:.1f}" for h in sorted(shape.half, reverse=True)) + " mm"


#: How a fitted shape stands in for a view's unseen back: "rays", where each seen point's ray
#: leaves a sphere, cylinder or box, and the hand keeps out of the whole shape; "off": no shape is
#: fitted.
SHAPE_PRIORS = ("off", "rays")
#: What the pipeline, the service and the benchmark use unless told otherwise: the rays' exits and
#: the solid; where no shape fits, the view's back is the fallback's as without a prior.
DEFAULT_SHAPE_PRIOR = "rays"


def shape_prior_words(mode: str) -> str:
    """The benchmark report's words for a shape-prior mode."""
    if mode == "off":
        return ""
    return ", or the rays' exits from a fitted sphere, cylinder or box where one explains the view"


def with_shape_prior(guess: BackGuess | None, mode: str) -> BackGuess | None:
    """``guess`` behind a shape prior of ``mode`` (SHAPE_PRIORS), or as it is for "off". Raises
    InputError for another mode."""
    if mode not in SHAPE_PRIORS:
        raise InputError(f"shape_prior must be one of {SHAPE_PRIORS}, got {mode!r}", "shape_prior")
    if mode == "off":
        return guess
    return ShapePriorCompletion(guess)


class ShapePriorCompletion:
    """A :class:`~model.dcog.occlusion.BackGuess`: the fitted shape's back where one explains the
    view, else ``fallback``'s (None: the rim sphere). It remembers its last view's fit, so the
    depths, the solid and the note of one view fit it once."""

    def __init__(self, fallback: BackGuess | None = None):
        self.fallback = fallback
        self._last: tuple[bytes, PrimitiveFit] | None = None

    def fit(self, q: np.ndarray, unit_m: float = 1.0) -> PrimitiveFit:
        """q: (N, 3) seen points in the camera frame (caller units, ``unit_m`` metres each) -> the
        shape fitted to them, metres, camera frame (its shape is None where none explains them)."""
        key = np.ascontiguousarray(q, dtype=np.float64).tobytes() + np.float64(unit_m).tobytes()
        if self._last is None or self._last[0] != key:
            self._last = (key, fit_primitive(np.asarray(q, dtype=np.float64) * unit_m))
        return self._last[1]

    def back_depths(self, q: np.ndarray, unit_m: float = 1.0) -> np.ndarray:
        """q: (N, 3) seen points in the camera frame (caller units) -> (N,) how far from the camera
        each point's ray leaves the object (caller units), at least MIN_THICKNESS_M behind the
        point. A ray that grazes past the fitted shape (noise at its rim) has the thinnest back."""
        shape = self.fit(q, unit_m).shape
        if shape is None:
            return back_depths(q, unit_m) if self.fallback is None else self.fallback.back_depths(q, unit_m)
        dist = np.linalg.norm(q, axis=1)
        exit_m = shape.exit(q / dist[:, None])
        thinnest = dist + MIN_THICKNESS_M / unit_m
        return np.where(np.isfinite(exit_m), np.maximum(exit_m / unit_m, thinnest), thinnest)

    def _seen_fit(self, points, camera, unit_m: float) -> tuple[np.ndarray, np.ndarray, PrimitiveFit]:
        """points: (N, 3), camera: (3,), caller frame and units -> (the camera frame's rotation,
        the camera, the fit of the points in that frame)."""
        c = np.asarray(camera, dtype=np.float64)
        rot, q = camera_frame(np.asarray(points, dtype=np.float64), c)
        return rot, c, self.fit(q, unit_m)

    def solid(self, points: np.ndarray, camera: np.ndarray, unit_m: float = 1.0) -> Primitive | None:
        """points: (N, 3) what the camera saw; camera: (3,) (caller frame and units, ``unit_m``
        metres each) -> the fitted shape in the caller's axes but metres (E_scene keeps the hand
        out of all of it, :mod:`model.dcog.solid`), or None where none fits."""
        rot, c, fit = self._seen_fit(points, camera, unit_m)
        return None if fit.shape is None else fit.shape.placed(rot, c * unit_m)

    def describe(self, points: np.ndarray, camera: np.ndarray, unit_m: float = 1.0) -> str:
        """points: (N, 3) what the camera saw; camera: (3,) (caller frame and units) -> a note
        saying what stands in for the view's back."""
        fit = self._seen_fit(points, camera, unit_m)[2]
        if fit.shape is not None:
            return (
                f"the view fits {shape_words(fit.shape)} ({1000 * fit.residual_m:.1f} mm median off it): its back "
                "is that shape's"
            )
        other = "the rim sphere" if self.fallback is None else "the learned completion"
        return f"no sphere, cylinder or box fits the view: {other} guesses its back"
