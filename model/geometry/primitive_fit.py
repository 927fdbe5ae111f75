"""A sphere, a cylinder or a box fitted to one side of an object, and where rays leave it.

Much of what people pick up is close to one of these (balls; cans; boxes and cartons). One camera
sees only the near side, but for these shapes the near side fixes the far one: a can's side shows
its radius and axis, two faces of a box show all three of its extents. :func:`fit_primitive`
tries each shape on a view's points and keeps the one that explains them, judged against how
rough the points are on their own (sensor noise), or None when none does; a shape's :meth:`exit`
then says how far along each camera ray the object ends.

Frames and units: the camera's frame (:func:`model.dcog.occlusion.camera_frame`: the camera at
the origin, z towards the points), metres.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares
from scipy.spatial import cKDTree

#: Neighbours of each point that its normal and roughness are read from.
NORMAL_NEIGHBOURS = 32
#: A shape explains a view when its median distance to the points is within this many times the
#: points' own median roughness (sensor noise), plus FIT_SLACK of the view's size (a real can is
#: not a perfect cylinder) and FIT_FLOOR_M; and its 90th-percentile distance within FIT_TAIL times
#: the same allowance made of the roughness's 90th percentile (no part of the view is far off it:
#: a bottle's neck, a mug's handle). Set on views of training-split objects, clean and noisy.
FIT_NOISE_FACTOR = 1.3
FIT_SLACK = 0.004
FIT_FLOOR_M = 0.0002
FIT_TAIL = 1.2
#: A fitted shape is no deeper along the view's rays (95th percentile) than this share of the
#: view's size: a guess that puts the back further than the object is wide is a wrong fit.
MAX_THICKNESS_SHARE = 1.0
#: A box is only fitted where at least two of its faces are seen, each by this share of the points:
#: one face says nothing of the depth behind it.
BOX_FACE_SHARE = 0.06
#: Normals within this angle of a face's direction belong to it.
FACE_ANGLE_DEG = 20.0
#: A cylinder's side points have normals at least this far (sine) from the axis.
SIDE_SINE = 0.87
#: A fitted round shape's radius is at most this share of the points' extent across it: a flat
#: face fits a huge sphere or bar as well as a plane, and says nothing of what lies behind it.
MAX_RADIUS_SHARE = 0.75
#: A round side (a cylinder's) is seen round to where it turns away from the camera on both
#: sides: the 5th and 95th percentiles of its points' angles about the axis (from the camera's
#: side) reach this share of that silhouette's angle. A gently curved face of something else fits
#: a wide round side too, but is seen over a narrow, lopsided arc of it.
ARC_SHARE = 0.6
#: The shape's extent along an axis is read between these percentiles of the points (strays that
#: outlier removal left stretch it no further).
EXTENT_PERCENTILES = (0.5, 99.5)


def _axial(p: np.ndarray, point: np.ndarray, axis: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """p: (N, 3) -> ((N,) heights along the unit ``axis`` from ``point``, (N,) distances from it)."""
    r = p - point
    h = r @ axis
    return h, np.linalg.norm(r - h[:, None] * axis, axis=1)


@dataclass(frozen=True)
class Sphere:
    centre: np.ndarray
    radius: float

    kind = "sphere"

    def distance(self, p: np.ndarray) -> np.ndarray:
        """p: (N, 3) -> (N,) unsigned distance to the surface."""
        return np.abs(np.linalg.norm(p - self.centre, axis=1) - self.radius)

    def exit(self, d: np.ndarray) -> np.ndarray:
        """d: (N, 3) unit ray directions from the origin -> (N,) how far along each the shape
        ends (NaN where the ray misses it)."""
        b = d @ self.centre
        disc = b**2 - (self.centre @ self.centre - self.radius**2)
        return np.where(disc >= 0, b + np.sqrt(np.maximum(disc, 0)), np.nan)

    def placed(self, rotation: np.ndarray, shift: np.ndarray) -> Sphere:
        """The same sphere where x' = x @ rotation + shift (rotation orthogonal; a mirror too)."""
        return Sphere(self.centre @ rotation + shift, self.radius)


@dataclass(frozen=True)
class Cylinder:
    """centre: (3,) the axis's midpoint between the caps; axis: (3,) unit."""

    centre: np.ndarray
    axis: np.ndarray
    radius: float
    half_length: float

    kind = "cylinder"

    def _local(self, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return _axial(p, self.centre, self.axis)

    def distance(self, p: np.ndarray) -> np.ndarray:
        h, rho = self._local(p)
        side, cap = rho - self.radius, np.abs(h) - self.half_length
        outside = np.hypot(np.maximum(side, 0), np.maximum(cap, 0))
        return np.where((side <= 0) & (cap <= 0), np.minimum(-side, -cap), outside)

    def exit(self, d: np.ndarray) -> np.ndarray:
        # The solid is the intersection of a slab along the axis and an infinite round bar.
        o = -self.centre
        oh, dh = o @ self.axis, d @ self.axis
        with np.errstate(divide="ignore", invalid="ignore"):
            t1, t2 = (-self.half_length - oh) / dh, (self.half_length - oh) / dh
        slab_in = np.where(np.abs(dh) > 1e-12, np.minimum(t1, t2), -np.inf)
        slab_out = np.where(
            np.abs(dh) > 1e-12, np.maximum(t1, t2), np.where(abs(oh) <= self.half_length, np.inf, -np.inf)
        )
        op, dp = o - oh * self.axis, d - dh[:, None] * self.axis
        a = np.einsum("ij,ij->i", dp, dp)
        b = dp @ op
        c = op @ op - self.radius**2
        disc = b**2 - a * c
        root = np.sqrt(np.maximum(disc, 0))
        with np.errstate(divide="ignore", invalid="ignore"):
            bar_in, bar_out = (-b - root) / a, (-b + root) / a
        # A ray along the axis is inside the bar everywhere or nowhere.
        along = a <= 1e-12
        bar_in = np.where(along, np.where(c <= 0, -np.inf, np.inf), np.where(disc >= 0, bar_in, np.inf))
        bar_out = np.where(along, np.where(c <= 0, np.inf, -np.inf), np.where(disc >= 0, bar_out, -np.inf))
        t_in, t_out = np.maximum(slab_in, bar_in), np.minimum(slab_out, bar_out)
        return np.where(t_in <= t_out, t_out, np.nan)

    def placed(self, rotation: np.ndarray, shift: np.ndarray) -> Cylinder:
        return Cylinder(self.centre @ rotation + shift, self.axis @ rotation, self.radius, self.half_length)


@dataclass(frozen=True)
class Box:
    """rotation: (3, 3) rows the box's axes; half: (3,) half extents along them."""

    centre: np.ndarray
    rotation: np.ndarray
    half: np.ndarray

    kind = "box"

    def distance(self, p: np.ndarray) -> np.ndarray:
        gap = np.abs((p - self.centre) @ self.rotation.T) - self.half
        outside = np.linalg.norm(np.maximum(gap, 0), axis=1)
        return np.where((gap <= 0).all(1), -gap.max(1), outside)

    def exit(self, d: np.ndarray) -> np.ndarray:
        o = (-self.centre) @ self.rotation.T
        dl = d @ self.rotation.T
        with np.errstate(divide="ignore", invalid="ignore"):
            t1, t2 = (-self.half - o) / dl, (self.half - o) / dl
        flat = np.abs(dl) < 1e-12
        inside = (np.abs(o) <= self.half)[None].repeat(len(d), 0)
        lo = np.where(flat, np.where(inside, -np.inf, np.inf), np.minimum(t1, t2)).max(1)
        hi = np.where(flat, np.where(inside, np.inf, -np.inf), np.maximum(t1, t2)).min(1)
        return np.where(lo <= hi, hi, np.nan)

    def placed(self, rotation: np.ndarray, shift: np.ndarray) -> Box:
        return Box(self.centre @ rotation + shift, self.rotation @ rotation, self.half)


Primitive = Sphere | Cylinder | Box


@dataclass(frozen=True)
class PrimitiveFit:
    """shape: the best shape, or None when none explains the view; residual_m: its median
    distance to the points; allowance_m: what it had to be within; rough_m: the points' median
    distance to their local planes; tried: each shape's (median, 90th percentile) distance."""

    shape: Primitive | None
    residual_m: float
    allowance_m: float
    rough_m: float
    tried: dict[str, tuple[float, float]]


def local_planes(p: np.ndarray, k: int = NORMAL_NEIGHBOURS) -> tuple[np.ndarray, np.ndarray]:
    """p: (N, 3) camera frame (z from the camera towards the points) -> ((N, 3) unit normals of
    the plane through each point's k nearest rays, (N,) the point's depth off that plane): the
    surface direction, and how rough the points are at the scale of a few spacings (sensor noise,
    on a smooth object). The plane is a fit of depth over the image, as a depth sensor's error
    lies along its rays: a plane fitted to noisy points in all directions would tilt to follow
    the noise and hide it."""
    k = min(k, len(p))
    ab = p[:, :2] / p[:, 2:]
    _, idx = cKDTree(ab).query(ab, k=k)
    nb = p[idx]
    a = np.concatenate([np.ones((len(p), k, 1)), nb[..., :2] - p[:, None, :2]], axis=2)
    ata = np.einsum("nki,nkj->nij", a, a) + 1e-12 * np.eye(3)
    coef = np.linalg.solve(ata, np.einsum("nki,nk->ni", a, nb[..., 2])[..., None])[..., 0]
    normal = np.stack([-coef[:, 1], -coef[:, 2], np.ones(len(p))], axis=1)
    normal /= np.linalg.norm(normal, axis=1, keepdims=True)
    return normal, np.abs(p[:, 2] - coef[:, 0])


def fit_sphere(p: np.ndarray, scale: float) -> Sphere | None:
    """p: (N, 3); scale: the noise size a robust loss allows (metres). None for a sphere too big
    to be the one seen (MAX_RADIUS_SHARE)."""
    a = np.c_[2 * p, np.ones(len(p))]
    sol = np.linalg.lstsq(a, (p**2).sum(1), rcond=None)[0]
    c0 = sol[:3]
    r0 = float(np.sqrt(max(sol[3] + c0 @ c0, 1e-12)))

    def res(x):
        return np.linalg.norm(p - x[:3], axis=1) - x[3]

    x = least_squares(res, np.r_[c0, r0], loss="soft_l1", f_scale=scale, max_nfev=50).x
    centre, radius = x[:3], abs(float(x[3]))
    if radius > MAX_RADIUS_SHARE * float(np.ptp(p, axis=0).max()):
        return None
    # seen round to its silhouette, as a round side is (ARC_SHARE): the points' angle from the
    # camera's direction about the centre reaches that share of the silhouette's
    reach = float(np.linalg.norm(centre))
    if reach > radius:
        off = (p - centre) / np.maximum(np.linalg.norm(p - centre, axis=1, keepdims=True), 1e-15)
        angle = np.arccos(np.clip(off @ (-centre / reach), -1.0, 1.0))
        if np.percentile(angle, 95) < ARC_SHARE * np.arccos(radius / reach):
            return None
    return Sphere(centre, radius)


def _circle(uv: np.ndarray) -> tuple[np.ndarray, float]:
    a = np.c_[2 * uv, np.ones(len(uv))]
    sol = np.linalg.lstsq(a, (uv**2).sum(1), rcond=None)[0]
    return sol[:2], float(np.sqrt(max(sol[2] + sol[:2] @ sol[:2], 1e-12)))


def _basis(axis: np.ndarray) -> np.ndarray:
    """(2, 3) two unit vectors perpendicular to ``axis`` and to each other."""
    x = np.cross(axis, [1.0, 0.0, 0.0] if abs(axis[0]) < 0.9 else [0.0, 1.0, 0.0])
    x /= np.linalg.norm(x)
    return np.stack([x, np.cross(axis, x)])


def _bar_residuals(x: np.ndarray, s: np.ndarray) -> np.ndarray:
    """x: (7,) a point on the axis, the axis (any length), the radius -> (N,) each point of s
    (N, 3) off the infinite round bar."""
    a = x[3:6] / np.linalg.norm(x[3:6])
    r = s - x[:3]
    return np.linalg.norm(r - (r @ a)[:, None] * a, axis=1) - x[6]


def _bar_jacobian(x: np.ndarray, s: np.ndarray) -> np.ndarray:
    """(N, 7) d :func:`_bar_residuals` / d x. With w a point's offset from the axis and u = w/|w|,
    moving the axis point by dp moves the distance by -u.dp, turning the axis (a = x/|x|) by dx
    moves it by -h u.dx/|x| (h the point's height along the axis), and the radius counts -1."""
    length = np.linalg.norm(x[3:6])
    a = x[3:6] / length
    r = s - x[:3]
    h = r @ a
    w = r - h[:, None] * a
    u = w / np.maximum(np.linalg.norm(w, axis=1, keepdims=True), 1e-15)
    return np.concatenate([-u, -(h / length)[:, None] * u, -np.ones((len(s), 1))], axis=1)


def _round_extent(p: np.ndarray, point: np.ndarray, axis: np.ndarray) -> tuple[float, float, float]:
    """-> (where the points begin and end along the axis through ``point``, heights from it (less
    strays: EXTENT_PERCENTILES); their widest extent across it), metres."""
    lo, hi = np.percentile((p - point) @ axis, EXTENT_PERCENTILES)
    return float(lo), float(hi), float(np.ptp(p @ _basis(axis).T, axis=0).max())


def fit_cylinder(p: np.ndarray, normals: np.ndarray, axis: np.ndarray, scale: float) -> Cylinder | None:
    """The cylinder round ``axis`` (a first guess, refined) whose side explains the points whose
    normals are perpendicular to it; its caps where the points end along it. None with too few
    side points or one too big to be the one seen (MAX_RADIUS_SHARE)."""
    for _ in range(2):
        side = np.linalg.norm(np.cross(normals, axis), axis=1) > SIDE_SINE
        if side.sum() < 20:
            return None
        s = p[side]
        b = _basis(axis)
        centre2, r0 = _circle(s @ b.T)
        c0 = centre2 @ b

        x = least_squares(
            _bar_residuals,
            np.r_[c0, axis, r0],
            jac=_bar_jacobian,
            loss="soft_l1",
            f_scale=scale,
            max_nfev=60,
            args=(s,),
        ).x
        axis = x[3:6] / np.linalg.norm(x[3:6])
        point, radius = x[:3], abs(float(x[6]))
    lo, hi, across = _round_extent(p, point, axis)
    if radius > MAX_RADIUS_SHARE * across or hi - lo <= 0 or not _arc_seen(s, point, axis, radius):
        return None
    return Cylinder(point + (lo + hi) / 2 * axis, axis, radius, float(hi - lo) / 2)


def _dominant(normals: np.ndarray, cos_tol: float, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """-> (the direction most normals lie within the angle of (either sign), which normals do)."""
    cand = normals[rng.choice(len(normals), size=min(300, len(normals)), replace=False)]
    support = (np.abs(cand @ normals.T) > cos_tol).sum(1)
    near = np.abs(normals @ cand[int(support.argmax())]) > cos_tol
    _, vec = np.linalg.eigh(normals[near].T @ normals[near])
    return vec[:, -1], near


def _rotated(omega: np.ndarray, rot: np.ndarray) -> np.ndarray:
    """rot: (3, 3) rows axes, turned by the rotation vector omega (3,)."""
    angle = float(np.linalg.norm(omega))
    if angle < 1e-15:
        return rot
    k = omega / angle
    cross = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    turn = np.eye(3) + np.sin(angle) * cross + (1 - np.cos(angle)) * cross @ cross
    return rot @ turn.T


def _refined_axes(p: np.ndarray, normals: np.ndarray, rot: np.ndarray, cos_tol: float, scale: float) -> np.ndarray:
    """rot: (3, 3) a box's first-guess axes (rows) -> the axes turned so that each seen face's
    points lie on one plane (robust least squares over the turn and each face's offset). Axes
    read off clusters of normals are a few degrees out, which on a large face is a millimetre
    at its edges."""
    faces = []
    for k in range(3):
        along = normals @ rot[k]
        for sign in (1.0, -1.0):
            on = sign * along > cos_tol
            if on.sum() >= 20:
                faces.append((k, on))
    if len(faces) < 2:
        return rot

    def res(x):
        r = _rotated(x[:3], rot)
        return np.concatenate([p[on] @ r[k] - x[3 + i] for i, (k, on) in enumerate(faces)])

    start = np.r_[np.zeros(3), [float(np.median(p[on] @ rot[k])) for k, on in faces]]
    x = least_squares(res, start, loss="soft_l1", f_scale=scale, max_nfev=40).x
    return _rotated(x[:3], rot)


def fit_box(p: np.ndarray, normals: np.ndarray, scale: float = 1e-3) -> Box | None:
    """The box whose axes are the directions of the two largest flat faces seen (refined so that
    each face's points lie on a plane; ``scale``: the noise size the robust loss allows, metres),
    its extents where the points end along them; None unless two faces are each seen by
    BOX_FACE_SHARE."""
    rng = np.random.default_rng(0)
    cos_tol = np.cos(np.radians(FACE_ANGLE_DEG))
    e1, near1 = _dominant(normals, cos_tol, rng)
    across = ~near1 & (np.abs(normals @ e1) < np.sin(np.radians(FACE_ANGLE_DEG)))
    if near1.mean() < BOX_FACE_SHARE or across.sum() < BOX_FACE_SHARE * len(p):
        return None
    e2, near2 = _dominant(normals[across], cos_tol, rng)
    if near2.sum() < BOX_FACE_SHARE * len(p):
        return None
    e2 = e2 - (e2 @ e1) * e1
    e2 /= np.linalg.norm(e2)
    rot = _refined_axes(p, normals, np.stack([e1, e2, np.cross(e1, e2)]), cos_tol, scale)
    u = p @ rot.T
    lo, hi = np.percentile(u, EXTENT_PERCENTILES, axis=0)
    return Box(((lo + hi) / 2) @ rot, rot, (hi - lo) / 2)


def _arc_seen(s: np.ndarray, point: np.ndarray, axis: np.ndarray, radius: float) -> bool:
    """s: (N, 3) a round side's points (camera frame) about the axis through ``point`` -> whether
    they run round it far enough on both sides (ARC_SHARE) to be the side of a round object."""
    o = -point - (-point @ axis) * axis  # the camera's offset from the axis
    reach = float(np.linalg.norm(o))
    if reach <= radius:
        return True  # seen from within the round side's radius (along the axis): every angle shows
    toward = o / reach
    r = s - point
    w = r - (r @ axis)[:, None] * axis
    angle = np.arctan2(w @ np.cross(axis, toward), w @ toward)
    lo, hi = np.percentile(angle, [5, 95])
    limit = ARC_SHARE * np.arccos(radius / reach)
    return bool(lo <= -limit and hi >= limit)


def _taper(cyl: Cylinder, p: np.ndarray, normals: np.ndarray) -> float:
    """How much the side points' distance from the axis changes from one cap to the other
    (metres): a cone or a bottle's shoulder, which noise can hide from the median residual."""
    side = np.linalg.norm(np.cross(normals, cyl.axis), axis=1) > SIDE_SINE
    h, rho = cyl._local(p[side])
    if side.sum() < 20 or np.ptp(h) <= 0:
        return 0.0
    slope = np.polyfit(h, rho, 1)[0]
    return abs(float(slope)) * 2 * cyl.half_length


def fit_primitive(p: np.ndarray) -> PrimitiveFit:
    """p: (N, 3) one view of an object (strays already removed), camera frame, metres -> the best
    of a sphere, cylinders about three first-guess axes and a box that explains the points
    (:data:`FIT_NOISE_FACTOR` and the constants after it), or a fit whose shape is None."""
    p = np.asarray(p, dtype=np.float64)
    normals, rough = local_planes(p)
    rough_m = float(np.median(rough))
    size = float(np.ptp(p, axis=0).max())
    allowance = FIT_NOISE_FACTOR * rough_m + FIT_SLACK * size + FIT_FLOOR_M
    tail_allowance = FIT_TAIL * (FIT_NOISE_FACTOR * float(np.percentile(rough, 90)) + FIT_SLACK * size + FIT_FLOOR_M)
    scale = max(rough_m, 1e-4)
    dist_p = np.linalg.norm(p, axis=1)
    tried: dict[str, tuple[float, float]] = {}

    def best_of(shapes: list[Primitive]) -> tuple[Primitive | None, float]:
        best, best_res = None, np.inf
        for shape in shapes:
            dist = shape.distance(p)
            med, tail = float(np.median(dist)), float(np.percentile(dist, 90))
            if shape.kind not in tried or med < tried[shape.kind][0]:
                tried[shape.kind] = (med, tail)
            exit_m = shape.exit(p / dist_p[:, None])
            thick = float(np.percentile(np.where(np.isfinite(exit_m), exit_m - dist_p, 0.0), 95))
            if med <= allowance and tail <= tail_allowance and thick <= MAX_THICKNESS_SHARE * size and med < best_res:
                best, best_res = shape, med
        return best, best_res

    sphere = fit_sphere(p, scale)
    shapes: list[Primitive] = [] if sphere is None else [sphere]
    _, vec = np.linalg.eigh(normals.T @ normals)
    for axis in vec.T:  # a can's axis is the direction its normals miss, unless its lid dominates
        cyl = fit_cylinder(p, normals, axis, scale)
        if cyl is not None and _taper(cyl, p, normals) <= 2 * allowance:
            shapes.append(cyl)
    box = fit_box(p, normals, scale)
    if box is not None:
        shapes.append(box)
    best, best_res = best_of(shapes)
    return PrimitiveFit(best, float(best_res) if best is not None else float("nan"), allowance, rough_m, tried)
