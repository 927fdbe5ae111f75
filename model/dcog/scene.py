"""What surrounds the object: a support plane it stands on, the camera it was seen from, the
part of it the hand must keep off.

:class:`Scene` is the caller's description (their frame and units). DCoG turns it into
:class:`SceneTerms` in its internal frame: E_scene keeps the hand above the plane, out of the
space behind the visible surface (:mod:`model.dcog.occlusion`) and AVOID_CLEARANCE_M from an
avoid region's points (:mod:`model.contact.regions`); initial hands start where they are free,
and a finished hand that still dips below the plane is lifted onto it.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
import torch
from scipy.spatial import cKDTree
from torch import Tensor

from ..contact.regions import AVOID_CLEARANCE_M, vector3
from ..errors import InputError
from ..geometry.farthest import farthest_point_ids
from ..geometry.primitive_fit import Primitive
from .energies import PEN_SCALE
from .inputs import UNIT_SCALE, ObjectFrame
from .occlusion import BackGuess, OcclusionGrid, camera_frame, occluded_depth, ray_completion
from .solid import SolidTerm

#: E_scene's scale: E_pen's, so that a vertex 1 mm into the table or the unseen object costs what
#: an object point 1 mm inside the hand does.
SCENE_SCALE = PEN_SCALE
#: No hand vertex of an answer lies further than this below the support plane (metres).
PLANE_TOLERANCE_M = 0.002
#: A plane with more of the object than this below it (beyond 5 mm) is taken to be the wrong way up.
MAX_BELOW_FRACTION = 0.1
#: E_scene reads at most this many avoid points (an even farthest-point spread of them); the
#: clearance it keeps is widened by their spacing so that no point between them comes closer.
MAX_AVOID_POINTS = 768
#: E_scene's avoid term is this many times the other terms' scale, and aims this far beyond the
#: clearance: a quadratic penalty as mild as E_pen's lets contact terms pull a hand a few mm in.
AVOID_SCALE = 10.0
AVOID_MARGIN_M = 0.001


def _check_side(height_m: np.ndarray) -> None:
    """height_m: (N,) the points' heights above the plane, metres."""
    below = float((height_m < -0.005).mean())
    if below > MAX_BELOW_FRACTION:
        raise InputError(
            f"{below:.0%} of the object lies more than 5 mm below the support plane: the normal must point "
            "to the object's side",
            "support_plane.normal",
        )


@dataclass(frozen=True)
class SupportPlane:
    """normal: (3,) unit, pointing to the side the object is on; point: (3,) on the plane, in the
    caller's frame and units."""

    normal: np.ndarray
    point: np.ndarray

    @classmethod
    def of(cls, normal, point) -> SupportPlane:
        n = vector3(normal, "support_plane.normal")
        length = float(np.linalg.norm(n))
        if length < 1e-9:
            raise InputError(
                "support_plane.normal has zero length: give the table's up direction", "support_plane.normal"
            )
        return cls(n / length, vector3(point, "support_plane.point"))

    def clearance(self, x: np.ndarray) -> np.ndarray:
        """(..., 3) caller frame and units -> (...) signed height above the plane, caller units."""
        return (np.asarray(x) - self.point) @ self.normal


@dataclass(frozen=True)
class Scene:
    """support_plane: the surface the object stands on, or None; camera: (3,) where the cloud was
    seen from (caller frame and units), or None for a cloud of the whole surface; seen: (N, 3) the
    points the camera saw, when the cloud DCoG gets also holds a guessed back
    (:meth:`completed`), and back: (M, 3) that back; None: the whole cloud is what it saw;
    avoid: (K, 3) points no hand vertex may come within AVOID_CLEARANCE_M of (an avoid region),
    or None; solid: a shape fitted to what the camera saw that the hand keeps out of
    (:mod:`model.dcog.solid`), in the caller's axes but metres, or None."""

    support_plane: SupportPlane | None = None
    camera: np.ndarray | None = None
    seen: np.ndarray | None = None
    back: np.ndarray | None = None
    avoid: np.ndarray | None = None
    solid: Primitive | None = None

    @classmethod
    def of(cls, support_plane: SupportPlane | None = None, camera=None) -> Scene:
        return cls(support_plane, None if camera is None else vector3(camera, "camera"))

    @property
    def empty(self) -> bool:
        return self.support_plane is None and self.camera is None and self.avoid is None

    def avoid_clearances(self, hands: np.ndarray) -> list[float | None]:
        """hands: (C, V, 3) caller frame and units -> each hand's distance to the nearest avoid
        point, caller units (None each without an avoid region)."""
        if self.avoid is None:
            return [None] * len(hands)
        tree = cKDTree(self.avoid)
        return [float(tree.query(np.asarray(v, dtype=np.float64))[0].min()) for v in hands]

    def completed(
        self, points: np.ndarray, unit_m: float = 1.0, guess: BackGuess | None = None
    ) -> tuple[np.ndarray, Scene]:
        """points: (N, 3) what the camera saw (caller frame and units, ``unit_m`` metres each) ->
        ((N + M, 3) those points then the guessed back, each point moved along its ray to where
        the ray leaves the object (:func:`model.dcog.occlusion.ray_completion`, by ``guess`` or
        the rim sphere); those under a support plane left out; this scene knowing which points
        were seen, and the solid the guess fitted to them where it fits one (a guess with
        ``solid(points, camera, unit_m)``, :class:`model.completion.shape_prior.ShapePriorCompletion`).
        Without a camera: (points, self)."""
        if self.camera is None:
            return points, self
        p = np.asarray(points, dtype=np.float64)
        back = ray_completion(p, self.camera, unit_m, guess)
        if self.support_plane is not None:  # nothing of the object lies under its table
            back = back[self.support_plane.clearance(back) >= 0]
        fitted = getattr(guess, "solid", None)
        solid = None if fitted is None else fitted(p, self.camera, unit_m)
        return np.concatenate([p, back]), replace(self, seen=p, back=back, solid=solid)

    def check(self, points: np.ndarray, units: str) -> None:
        """Raise InputError where the scene contradicts the cloud (N, 3), caller frame and ``units``:
        an object mostly below its support plane, a camera that cannot see every point."""
        if self.support_plane is not None:
            _check_side(self.support_plane.clearance(points) * UNIT_SCALE.get(units, 1.0))
        if self.camera is not None:
            camera_frame(np.asarray(points, dtype=np.float64), self.camera)

    def mirrored(self) -> Scene:
        """The scene through x = 0 of its frame (for a left hand's mirrored cloud)."""
        m = np.array([-1.0, 1.0, 1.0])
        p = self.support_plane
        return Scene(
            None if p is None else SupportPlane(p.normal * m, p.point * m),
            *(None if a is None else np.asarray(a) * m for a in (self.camera, self.seen, self.back, self.avoid)),
            solid=None if self.solid is None else self.solid.placed(np.diag(m), np.zeros(3)),
        )

    def to_json(self) -> dict:
        """The stored form: {"camera": [x, y, z] | None, "support_plane": {"normal", "point"} | None}."""
        p = self.support_plane
        return {
            "camera": None if self.camera is None else self.camera.tolist(),
            "support_plane": None if p is None else {"normal": p.normal.tolist(), "point": p.point.tolist()},
        }

    @classmethod
    def from_json(cls, d: dict | None) -> Scene:
        d = d or {}
        plane = d.get("support_plane")
        return cls.of(None if plane is None else SupportPlane.of(plane["normal"], plane["point"]), d.get("camera"))

    def terms(
        self,
        points_m: np.ndarray,
        frame: ObjectFrame,
        dtype=torch.float32,
        device="cpu",
    ) -> SceneTerms:
        """The scene in DCoG's frame; points_m: (N, 3) the cloud there (metres, centred).
        Raises InputError for a plane the object is mostly below, or a camera that cannot see the
        cloud."""
        plane = occ = avoid = solid = None
        if self.support_plane is not None:
            n = self.support_plane.normal
            d = float((self.support_plane.point * frame.scale - frame.centroid_m) @ n)
            seen = points_m if self.seen is None else self.seen * frame.scale - frame.centroid_m
            _check_side(seen @ n - d)
            plane = (torch.as_tensor(n, dtype=dtype, device=device), d)
        if self.camera is not None:
            c = self.camera * frame.scale - frame.centroid_m
            seen = points_m if self.seen is None else self.seen * frame.scale - frame.centroid_m
            back = None if self.back is None else self.back * frame.scale - frame.centroid_m
            occ = OcclusionGrid.build(seen, c, dtype, device, back)
        if self.avoid is not None:
            avoid = _avoid_terms(self.avoid * frame.scale - frame.centroid_m, dtype, device)
        if self.solid is not None:
            solid = SolidTerm.of(self.solid.placed(np.eye(3), -frame.centroid_m), dtype, device)
        return SceneTerms(plane, occ, avoid, solid)


def _avoid_terms(points_m: np.ndarray, dtype, device) -> tuple[Tensor, float]:
    """points_m: (K, 3) avoid points, DCoG's frame -> (their spread, (≤ MAX_AVOID_POINTS, 3)), the
    clearance to keep from it (metres)."""
    if len(points_m) <= MAX_AVOID_POINTS:
        return torch.as_tensor(points_m, dtype=dtype, device=device), AVOID_CLEARANCE_M
    ids = farthest_point_ids(points_m, MAX_AVOID_POINTS)
    # Every avoid point lies within `gap` of the spread, so clearing it by 5 mm + gap clears them all.
    gap = float(cKDTree(points_m[ids]).query(points_m)[0].max())
    return torch.as_tensor(points_m[ids], dtype=dtype, device=device), AVOID_CLEARANCE_M + gap


@dataclass(frozen=True)
class SceneTerms:
    """plane: (unit normal (3,), offset d) with the free side n·x > d, metres; occlusion: the
    camera's occupied slab; avoid: (points (K, 3), clearance) the hand keeps that far from those
    points, metres; solid: a fitted shape the hand keeps out of; any may be None."""

    plane: tuple[Tensor, float] | None
    occlusion: OcclusionGrid | None
    avoid: tuple[Tensor, float] | None = None
    solid: SolidTerm | None = None

    @property
    def like(self) -> Tensor:
        """A tensor of the terms' dtype and device."""
        if self.plane is not None:
            return self.plane[0]
        if self.avoid is not None:
            return self.avoid[0]
        return self.occlusion.depth if self.occlusion is not None else self.solid.centre

    def clearance(self, v: Tensor) -> Tensor:
        """v: (B, V, 3) -> (B, V) height above the plane, metres (the plane must exist)."""
        n, d = self.plane
        return v @ n - d

    def energy(self, v: Tensor) -> Tensor:
        """E_scene (B,) = SCENE_SCALE Σ_i (max(0, −h_i)² + o_i² + s_i² + max(0, c − a_i)²) over the
        vertices v (B, V, 3): h the height above the plane, o the depth inside the occupied slab, s
        the depth inside the fitted solid, a the distance to the nearest avoid point and c the
        clearance kept from them."""
        e = v.new_zeros(v.shape[0])
        if self.plane is not None:
            e = e + (torch.relu(-self.clearance(v)) ** 2).sum(1)
        if self.occlusion is not None:
            e = e + (occluded_depth(v, self.occlusion) ** 2).sum(1)
        if self.solid is not None:
            e = e + (self.solid.depth(v) ** 2).sum(1)
        if self.avoid is not None:
            pts, clearance = self.avoid
            a = torch.cdist(v, pts.expand(v.shape[0], -1, -1)).min(-1).values
            e = e + AVOID_SCALE * (torch.relu(clearance + AVOID_MARGIN_M - a) ** 2).sum(1)
        return SCENE_SCALE * e
