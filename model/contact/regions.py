"""Regions of the object a caller names: where the fingertips must touch, and where the hand must not go.

A :class:`PointRegion` is one of three forms, each in the caller's frame and units:

- ``{"mask": [bool per point]}``: the points themselves;
- ``{"box": {"min": [x, y, z], "max": [x, y, z]}}``: an axis-aligned box;
- ``{"sphere": {"center": [x, y, z], "radius": r}}``.

:meth:`PointRegion.select` turns it into a mask over a cloud. A *contact* region restricts every
fingertip's contact map to its points (:mod:`model.cvae.decoding`, :mod:`model.contact.proposer`);
an *avoid* region becomes points the hand keeps :data:`AVOID_CLEARANCE_M` from
(:mod:`model.dcog.scene`). Either raises :class:`~model.errors.InputError` naming its field when it
is malformed or selects too few points to grasp by.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from ..errors import InputError

REGION_FORMS = ("mask", "box", "sphere")
#: A contact region needs points for all five fingertips: five patches of a few points each.
MIN_CONTACT_POINTS = 20
#: No hand vertex comes closer than this to an avoid region's points (metres).
AVOID_CLEARANCE_M = 0.005
#: Contact points keep this far from an avoid region: a fingertip pad touching a point spreads
#: about 5 mm around it, and must still clear the region by AVOID_CLEARANCE_M.
AVOID_CONTACT_GAP_M = 0.01


def vector3(value, name: str) -> np.ndarray:
    """(3,) float64 of a caller's 3 finite numbers; InputError naming ``name`` otherwise."""
    try:
        a = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise InputError(f"{name} must be 3 numbers, got {value!r}", name) from None
    if a.shape != (3,) or not np.all(np.isfinite(a)):
        raise InputError(f"{name} must be 3 finite numbers, got {value!r}", name)
    return a


@dataclass(frozen=True)
class PointRegion:
    """kind: 'mask', 'box' or 'sphere'; mask: (N,) bool for 'mask'; low / high: (3,) the box's
    corners; center / radius: the sphere's. Caller frame and units; field: the request field it
    came from, for error messages ('contact_region' or 'avoid_region')."""

    kind: str
    field: str
    mask: np.ndarray | None = None
    low: np.ndarray | None = None
    high: np.ndarray | None = None
    center: np.ndarray | None = None
    radius: float | None = None

    @classmethod
    def of(cls, spec: dict, field: str) -> PointRegion:
        """The region of its JSON form (module docstring). Raises InputError naming ``field``."""
        if not isinstance(spec, dict) or len(spec) != 1 or next(iter(spec)) not in REGION_FORMS:
            keys = sorted(spec) if isinstance(spec, dict) else type(spec).__name__
            raise InputError(f"{field} must have exactly one of {list(REGION_FORMS)}, got {keys}", field)
        kind, body = next(iter(spec.items()))
        if kind == "mask":
            m = np.asarray(body)
            if m.ndim != 1 or not (m.dtype == bool or (m.dtype.kind in "iu" and np.isin(m, (0, 1)).all())):
                raise InputError(f"{field}.mask must be a list of booleans, one per point", f"{field}.mask")
            return cls("mask", field, mask=m.astype(bool))
        if not isinstance(body, dict):
            raise InputError(f"{field}.{kind} must be an object", f"{field}.{kind}")
        if kind == "box":
            for key in ("min", "max"):
                if key not in body:
                    raise InputError(f"{field}.box needs 'min' and 'max'", f"{field}.box.{key}")
            lo, hi = vector3(body["min"], f"{field}.box.min"), vector3(body["max"], f"{field}.box.max")
            if np.any(hi <= lo):
                raise InputError(
                    f"{field}.box is empty: max must exceed min on every axis, got min {lo.tolist()} max {hi.tolist()}",
                    f"{field}.box",
                )
            return cls("box", field, low=lo, high=hi)
        for key in ("center", "radius"):
            if key not in body:
                raise InputError(f"{field}.sphere needs 'center' and 'radius'", f"{field}.sphere.{key}")
        c = vector3(body["center"], f"{field}.sphere.center")
        try:
            r = float(body["radius"])
        except (TypeError, ValueError):
            raise InputError(f"{field}.sphere.radius must be a number", f"{field}.sphere.radius") from None
        if not (np.isfinite(r) and r > 0):
            raise InputError(f"{field}.sphere.radius must be > 0, got {body['radius']!r}", f"{field}.sphere.radius")
        return cls("sphere", field, center=c, radius=r)

    @classmethod
    def parse(cls, text: str, field: str) -> PointRegion:
        """The CLI's form: ``box:x0,y0,z0,x1,y1,z1``, ``sphere:cx,cy,cz,r`` or a ``.npy`` path of
        booleans (one per point)."""
        kind, _, rest = text.partition(":")
        if kind in ("box", "sphere") and rest:
            try:
                v = [float(x) for x in rest.split(",")]
            except ValueError:
                raise InputError(f"{field}: {kind} wants numbers separated by commas, got {rest!r}", field) from None
            if kind == "box" and len(v) == 6:
                return cls.of({"box": {"min": v[:3], "max": v[3:]}}, field)
            if kind == "sphere" and len(v) == 4:
                return cls.of({"sphere": {"center": v[:3], "radius": v[3]}}, field)
            raise InputError(f"{field}: {kind} wants {6 if kind == 'box' else 4} numbers, got {len(v)}", field)
        if text.endswith(".npy"):
            try:
                m = np.load(text, allow_pickle=False)
            except (OSError, ValueError) as exc:
                raise InputError(f"{field}: cannot read {text} ({exc})", field) from None
            return cls.of({"mask": m.reshape(-1)}, field)
        raise InputError(
            f"{field} must be box:x0,y0,z0,x1,y1,z1, sphere:cx,cy,cz,r or a .npy mask, got {text!r}", field
        )

    def select(self, points: np.ndarray) -> np.ndarray:
        """points: (N, 3) caller frame and units -> (N,) bool, the points inside. Raises InputError
        for a mask of another length."""
        p = np.asarray(points, dtype=np.float64)
        if self.kind == "mask":
            if len(self.mask) != len(p):
                raise InputError(
                    f"{self.field}.mask has {len(self.mask)} entries but the cloud has {len(p)} points",
                    f"{self.field}.mask",
                )
            return self.mask.copy()
        if self.kind == "box":
            return np.all((p >= self.low) & (p <= self.high), axis=1)
        return np.square(p - self.center).sum(1) <= self.radius**2

    def mirrored(self) -> PointRegion:
        """The region through the plane x = 0 (for a left hand's mirrored cloud)."""
        m = np.array([-1.0, 1.0, 1.0])
        if self.kind == "box":
            return PointRegion("box", self.field, low=self.low * m, high=self.high * m)._sorted()
        if self.kind == "sphere":
            return PointRegion("sphere", self.field, center=self.center * m, radius=self.radius)
        return self

    def _sorted(self) -> PointRegion:
        lo, hi = np.minimum(self.low, self.high), np.maximum(self.low, self.high)
        return PointRegion("box", self.field, low=lo, high=hi)

    def to_json(self) -> dict:
        if self.kind == "mask":
            return {"mask": self.mask.tolist()}
        if self.kind == "box":
            return {"box": {"min": self.low.tolist(), "max": self.high.tolist()}}
        return {"sphere": {"center": self.center.tolist(), "radius": self.radius}}


def contact_mask(region: PointRegion | None, points: np.ndarray, kept: np.ndarray | None = None) -> np.ndarray | None:
    """(N,) bool: the points fingertips may touch, or None for no region. kept: (N,) the points
    that are grasped on (outliers out). Raises InputError naming the field when fewer than
    MIN_CONTACT_POINTS of them are left."""
    if region is None:
        return None
    inside = region.select(points)
    n = int((inside if kept is None else inside & kept).sum())
    if n < MIN_CONTACT_POINTS:
        raise InputError(
            f"{region.field} holds {n} of the cloud's {len(inside)} points; a grasp needs at least "
            f"{MIN_CONTACT_POINTS} for five fingertips: make it larger",
            region.field,
        )
    return inside


def avoid_mask(region: PointRegion | None, points: np.ndarray, kept: np.ndarray | None = None) -> np.ndarray | None:
    """(N,) bool: the points the hand keeps clear of, or None. Raises InputError naming the
    field when the region holds no point, or every point the hand could touch."""
    if region is None:
        return None
    inside = region.select(points)
    live = inside if kept is None else inside & kept
    total = len(inside) if kept is None else int(kept.sum())
    if not live.any():
        raise InputError(f"{region.field} holds none of the cloud's points: nothing to avoid", region.field)
    if total - int(live.sum()) < MIN_CONTACT_POINTS:
        raise InputError(
            f"{region.field} covers {int(live.sum())} of the cloud's {total} points, leaving fewer than "
            f"{MIN_CONTACT_POINTS} to grasp by: make it smaller",
            region.field,
        )
    return inside


def allowed_points(
    contact: np.ndarray | None, avoid: np.ndarray | None, cloud: np.ndarray, scale: float
) -> np.ndarray | None:
    """(M,) bool, the points a fingertip may be given: inside the contact region and
    AVOID_CONTACT_GAP_M from the avoid one, or None for no region. contact / avoid: (M,) masks
    over ``cloud`` (M, 3); scale: metres per unit of the cloud. Raises InputError naming the
    region when fewer than MIN_CONTACT_POINTS are left."""
    if contact is None and avoid is None:
        return None
    out = np.ones(len(cloud), dtype=bool)
    if contact is not None:
        out &= contact
    if avoid is not None:
        gap = cKDTree(cloud[avoid]).query(cloud, distance_upper_bound=AVOID_CONTACT_GAP_M / scale)[0]
        out &= ~avoid & ~np.isfinite(gap)
    if out.sum() < MIN_CONTACT_POINTS:
        field = "contact_region" if contact is not None else "avoid_region"
        where = "inside contact_region and " if contact is not None else ""
        raise InputError(
            f"{int(out.sum())} points lie {where}{AVOID_CONTACT_GAP_M * 100:.0f} cm clear of avoid_region; a grasp "
            f"needs at least {MIN_CONTACT_POINTS} to touch",
            field,
        )
    return out
