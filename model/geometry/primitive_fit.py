"""A sphere, a cylinder, a box or a solid of revolution fitted to one side of an object, and where
rays leave it.

Much of what people pick up is close to one of these (balls; cans; boxes and cartons; bottles,
cups, cones and handles). One camera sees only the near side, but for these shapes the near side
fixes the far one: a can's side shows its radius and axis, two faces of a box show all three of
its extents, and each slice of a bottle across its axis is a circle whose seen arc gives its
radius (every normal of such a surface meets the axis). :func:`fit_primitive` tries each shape on
a view's points and keeps the one that explains them, judged against how rough the points are on
their own (sensor noise), or None when none does; a shape's :meth:`exit` then says how far along
each camera ray the object ends.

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
#: a bottle's neck, a mug's handle). Set on views of training-split objects, clean and noisy
#: (bench/results/shape_prior_v1).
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
#: A solid of revolution's profile: its radius at this many evenly spaced heights along the
#: side points, straight between (a bottle's shoulder and neck, a cone, a capsule's ends).
PROFILE_KNOTS = 6
#: The side points of a solid of revolution have normals at least this far (sine) from its axis;
#: the others lie on its caps.
PROFILE_SIDE_SINE = 0.5
#: A solid of revolution is only fitted where this share of the points lie on its side: a lid
#: alone fits a disc round any axis along its normal.
PROFILE_SIDE_SHARE = 0.4
#: Side points a profile is fitted to, at most (drawn at random, a fixed seed).
PROFILE_POINTS = 800
#: How strongly the profile is kept straight (a bend at a knot costs as much as this many side
#: points each as far off it): a profile free to bend follows the noise.
PROFILE_STIFFNESS = 0.5
#: An end of a solid of revolution wider than this share of its widest radius must be seen (its
#: cap, or its side there facing the camera): else the object may go on past it (:func:`_end_seen`).
OPEN_END_SHARE = 0.3
#: The points within this share of the length of an end are read for it.
END_BAND = 0.1
#: The side at a seen end faces the camera: the median cosine between its normals and the rays.
END_FACING = 0.3
#: A solid of revolution bends to fit more than a sphere, a cylinder or a box: it stands in for
#: one that explains the view only where its median distance to the points is below this share of
#: that shape's (a cone's noisy view is close enough to a cylinder, but not as close).
REVOLUTION_GAIN = 0.5
#: A round side (a cylinder's, a solid of revolution's) is seen round to where it turns away from
#: the camera on both sides: the 5th and 95th percentiles of its points' angles about the axis
#: (from the camera's side) reach this share of that silhouette's angle. A gently curved face of
#: something else fits a wide round side too, but is seen over a narrow, lopsided arc of it.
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

    def sample_surface(self, n: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
        """-> ((n, 3) points uniform over the surface, (n, 3) their outward normals)."""
        normal = rng.normal(size=(n, 3))
        normal /= np.linalg.norm(normal, axis=1, keepdims=True)
        return self.centre + self.radius * normal, normal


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

    def sample_surface(self, n: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
        r, L = self.radius, self.half_length
        side, lid = 4 * np.pi * r * L, np.pi * r**2
        where = rng.choice(3, size=n, p=np.array([side, lid, lid]) / (side + 2 * lid))
        theta = rng.uniform(0, 2 * np.pi, n)
        u, v = _basis(self.axis)
        around = np.cos(theta)[:, None] * u + np.sin(theta)[:, None] * v
        h = np.where(where == 0, rng.uniform(-L, L, n), np.where(where == 1, L, -L))
        rho = np.where(where == 0, r, r * np.sqrt(rng.uniform(0, 1, n)))
        normal = np.where((where == 0)[:, None], around, np.where((where == 1)[:, None], 1.0, -1.0) * self.axis)
        return self.centre + h[:, None] * self.axis + rho[:, None] * around, normal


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

    def sample_surface(self, n: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
        h = self.half
        area = np.array([h[1] * h[2], h[0] * h[2], h[0] * h[1]])
        axis = rng.choice(3, size=n, p=area / area.sum())
        sign = rng.choice([-1.0, 1.0], size=n)
        local = rng.uniform(-1, 1, size=(n, 3)) * h
        local[np.arange(n), axis] = sign * h[axis]
        normal = np.zeros((n, 3))
        normal[np.arange(n), axis] = sign
        return self.centre + local @ self.rotation, normal @ self.rotation


def _outline_distance(hr: np.ndarray, outline: np.ndarray) -> np.ndarray:
    """hr: (N, 2) points as (height, radius); outline: (K, 2) a polyline -> (N,) distance to it."""
    a, ab = outline[:-1], np.diff(outline, axis=0)
    rel = hr[:, None, :] - a[None]
    t = np.clip((rel * ab).sum(-1) / np.maximum((ab * ab).sum(-1), 1e-30), 0.0, 1.0)
    return np.linalg.norm(rel - t[..., None] * ab, axis=-1).min(1)


@dataclass(frozen=True)
class Revolution:
    """A solid of revolution: a bottle, a cone, a capsule, a vase. centre: (3,) a point on the
    axis; axis: (3,) unit; heights: (M,) increasing, along the axis from the centre; radii: (M,)
    >= 0, the profile's radius at each height, straight between. The solid is every point whose
    height lies within heights[0]..heights[-1] and whose distance from the axis is within the
    profile there: flat caps at both ends (a point, where the radius there is 0)."""

    centre: np.ndarray
    axis: np.ndarray
    heights: np.ndarray
    radii: np.ndarray

    kind = "revolution"

    def _local(self, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return _axial(p, self.centre, self.axis)

    def outline(self) -> np.ndarray:
        """(M + 2, 2) the surface as a polyline of (height, radius): up the first cap, along the
        profile, down the last cap (the axis itself is no surface)."""
        h, r = self.heights, self.radii
        return np.r_[[[h[0], 0.0]], np.c_[h, r], [[h[-1], 0.0]]]

    def distance(self, p: np.ndarray) -> np.ndarray:
        return _outline_distance(np.c_[self._local(p)], self.outline())

    def _inside(self, p: np.ndarray) -> np.ndarray:
        h, rho = self._local(p)
        return (h >= self.heights[0]) & (h <= self.heights[-1]) & (rho <= np.interp(h, self.heights, self.radii))

    def exit(self, d: np.ndarray, samples: int = 256, refine: int = 24) -> np.ndarray:
        """Where each ray (from the origin) first leaves the solid after first entering it: a
        bottle's neck can be left and entered again further on. Found by stepping through the
        solid's bounding sphere in ``samples`` steps and halving the last one ``refine`` times; a
        ray that steps over all of it (a graze thinner than a step) has no exit (NaN)."""
        mid = (self.heights[0] + self.heights[-1]) / 2
        ball = self.centre + mid * self.axis
        reach = float(np.hypot((self.heights[-1] - self.heights[0]) / 2, self.radii.max()))
        b = d @ ball
        disc = b**2 - (ball @ ball - reach**2)
        root = np.sqrt(np.maximum(disc, 0))
        t0, t1 = b - root, b + root
        t = t0[:, None] + (t1 - t0)[:, None] * (np.arange(samples) + 0.5) / samples
        inside = self._inside((t[..., None] * d[:, None, :]).reshape(-1, 3)).reshape(len(d), samples)
        inside &= (disc >= 0)[:, None]
        entered = np.maximum.accumulate(inside, axis=1)
        left = entered & ~inside
        hit = inside.any(1)
        last_in = np.where(left.any(1), left.argmax(1) - 1, samples - 1)
        rows = np.arange(len(d))
        lo = t[rows, np.maximum(last_in, 0)]
        hi = np.where(last_in + 1 < samples, t[rows, np.minimum(last_in + 1, samples - 1)], t1)
        for _ in range(refine):
            half = (lo + hi) / 2
            ins = self._inside(half[:, None] * d)
            lo, hi = np.where(ins, half, lo), np.where(ins, hi, half)
        return np.where(hit, (lo + hi) / 2, np.nan)

    def placed(self, rotation: np.ndarray, shift: np.ndarray) -> Revolution:
        return Revolution(self.centre @ rotation + shift, self.axis @ rotation, self.heights, self.radii)

    def sample_surface(self, n: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
        o = self.outline()
        a, b = o[:-1], o[1:]
        length = np.linalg.norm(b - a, axis=1)
        area = np.pi * (a[:, 1] + b[:, 1]) * length  # each piece sweeps a band of a cone, a disc or a tube
        piece = rng.choice(len(area), size=n, p=area / area.sum())
        ra, grow = a[piece, 1], b[piece, 1] - a[piece, 1]
        u = rng.uniform(0, 1, n)
        # the band's area grows with its radius: invert that share along the piece
        with np.errstate(divide="ignore", invalid="ignore"):
            t = np.where(
                np.abs(grow) > 1e-12 * np.maximum(ra, 1e-12),
                (-ra + np.sqrt(ra**2 + 2 * grow * u * (ra + grow / 2))) / grow,
                u,
            )
        t = np.clip(np.nan_to_num(t, nan=0.5), 0.0, 1.0)
        hr = a[piece] + t[:, None] * (b[piece] - a[piece])
        step = (b - a)[piece] / np.maximum(length[piece], 1e-30)[:, None]
        theta = rng.uniform(0, 2 * np.pi, n)
        u_, v_ = _basis(self.axis)
        around = np.cos(theta)[:, None] * u_ + np.sin(theta)[:, None] * v_
        # the outline runs clockwise in the (height, radius) plane, so outward is the step turned left
        normal = -step[:, 1:2] * self.axis + step[:, 0:1] * around
        return self.centre + hr[:, 0:1] * self.axis + hr[:, 1:2] * around, normal


Primitive = Sphere | Cylinder | Box | Revolution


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


def _hats(t: np.ndarray, knots: int) -> np.ndarray:
    """t: (N,) in [0, 1] -> (N, knots) weights of the straight-piece profile's knots at t."""
    x = np.clip(t, 0.0, 1.0) * (knots - 1)
    return np.maximum(0.0, 1.0 - np.abs(x[:, None] - np.arange(knots)[None]))


def _profile_residuals(x: np.ndarray, s: np.ndarray, span: tuple[float, float], knots: int, stiff: float) -> np.ndarray:
    """x: a point on the axis (3), the axis (3, any length), the knots' radii -> each side point of
    s (N, 3) off the profile radially, then the profile's bends at its inner knots (x stiff)."""
    a = x[3:6] / np.linalg.norm(x[3:6])
    r = s - x[:3]
    h = r @ a
    rho = np.linalg.norm(r - h[:, None] * a, axis=1)
    c = x[6:]
    t = (h - span[0]) / (span[1] - span[0])
    return np.r_[rho - _hats(t, knots) @ c, stiff * (c[:-2] - 2 * c[1:-1] + c[2:])]


def _profile_jacobian(x: np.ndarray, s: np.ndarray, span: tuple[float, float], knots: int, stiff: float) -> np.ndarray:
    """d :func:`_profile_residuals` / d x: the radial part as :func:`_bar_jacobian`'s, less the
    profile's slope R' times the height's own change (the height moves with the axis point by -a
    and with the axis by w / |x|, w the point's offset from the axis); -1 per knot's weight."""
    length = np.linalg.norm(x[3:6])
    a = x[3:6] / length
    r = s - x[:3]
    h = r @ a
    w = r - h[:, None] * a
    u = w / np.maximum(np.linalg.norm(w, axis=1, keepdims=True), 1e-15)
    c, width = x[6:], span[1] - span[0]
    t = (h - span[0]) / width
    piece = np.clip(np.floor(t * (knots - 1)), 0, knots - 2).astype(int)
    slope = np.where((t >= 0) & (t <= 1), (c[piece + 1] - c[piece]) * (knots - 1), 0.0) / width
    top = np.concatenate(
        [-u + slope[:, None] * a, -(h / length)[:, None] * u - (slope / length)[:, None] * w, -_hats(t, knots)], axis=1
    )
    bend = np.zeros((knots - 2, len(x)))
    for i in range(knots - 2):
        bend[i, 6 + i : 9 + i] = stiff * np.array([1.0, -2.0, 1.0])
    return np.concatenate([top, bend])


def fit_revolution(p: np.ndarray, normals: np.ndarray, axis: np.ndarray, scale: float) -> Revolution | None:
    """The solid of revolution round ``axis`` (a first guess, refined) whose profile explains the
    side points, its caps where the points end along it. Every normal of such a surface meets the
    axis, which places the axis; the profile is then fitted with it (robust least squares). None
    where too few points lie on its side (PROFILE_SIDE_SHARE) or one too big to be the one seen
    (MAX_RADIUS_SHARE)."""
    side = np.linalg.norm(np.cross(normals, axis), axis=1) > PROFILE_SIDE_SINE
    if side.mean() < PROFILE_SIDE_SHARE:
        return None
    s, ns = p[side], normals[side]
    if len(s) > PROFILE_POINTS:  # the profile has a few knots: more points only cost time
        pick = np.random.default_rng(0).choice(len(s), PROFILE_POINTS, replace=False)
        s, ns = s[pick], ns[pick]
    m = np.cross(axis, ns)  # a normal line meets the axis where (s - c) . (axis x n) = 0
    c0 = np.linalg.lstsq(m, (s * m).sum(1), rcond=None)[0]
    h = (s - c0) @ axis
    span = tuple(float(v) for v in np.percentile(h, EXTENT_PERCENTILES))
    if span[1] - span[0] <= 0:
        return None
    r0 = np.linalg.norm((s - c0) - h[:, None] * axis, axis=1)
    t = (h - span[0]) / (span[1] - span[0])
    radii0 = np.linalg.lstsq(_hats(t, PROFILE_KNOTS), r0, rcond=None)[0]
    stiff = PROFILE_STIFFNESS * np.sqrt(len(s) / PROFILE_KNOTS)
    x = least_squares(
        _profile_residuals,
        np.r_[c0, axis, radii0],
        jac=_profile_jacobian,
        loss="soft_l1",
        f_scale=scale,
        max_nfev=100,
        args=(s, span, PROFILE_KNOTS, stiff),
    ).x
    axis = x[3:6] / np.linalg.norm(x[3:6])
    point, radii = x[:3], np.maximum(x[6:], 0.0)
    lo, hi, across = _round_extent(p, point, axis)
    if radii.max() > MAX_RADIUS_SHARE * across or hi - lo <= 0:
        return None
    t = ((s - point) @ axis - span[0]) / (span[1] - span[0])
    if not _arc_seen(s, point, axis, float(np.median(_hats(t, PROFILE_KNOTS) @ radii))):
        return None
    knots_h = span[0] + (span[1] - span[0]) * np.linspace(0, 1, PROFILE_KNOTS)
    keep = (knots_h > lo) & (knots_h < hi)
    heights = np.r_[lo, knots_h[keep], hi]
    ends = np.interp([lo, hi], knots_h, radii)  # flat beyond the side points
    for end, radius in zip((lo, hi), ends, strict=True):
        if radius > OPEN_END_SHARE * radii.max() and not _end_seen(p, normals, point, axis, end, hi - lo):
            return None
    return Revolution(point, axis, heights, np.r_[ends[0], radii[keep], ends[1]])


def _end_seen(
    p: np.ndarray, normals: np.ndarray, point: np.ndarray, axis: np.ndarray, end: float, length: float
) -> bool:
    """Whether the view shows where a solid of revolution ends at height ``end``: its cap is seen,
    or its side there faces the camera. Where the side points only run out at the silhouette (a
    ball seen along the axis, the far half of a can seen end on), the object goes on unseen."""
    h = (p - point) @ axis
    near = np.abs(h - end) <= END_BAND * length
    cap = near & (np.abs(normals @ axis) > np.sqrt(1 - PROFILE_SIDE_SINE**2))
    if cap.sum() >= 20:
        return True
    side = near & ~cap
    if side.sum() < 20:
        return False
    facing = np.abs(np.einsum("ij,ij->i", normals[side], p[side])) / np.linalg.norm(p[side], axis=1)
    return float(np.median(facing)) >= END_FACING


def _taper(cyl: Cylinder, p: np.ndarray, normals: np.ndarray) -> float:
    """How much the side points' distance from the axis changes from one cap to the other
    (metres): a cone or a bottle's shoulder, which noise can hide from the median residual."""
    side = np.linalg.norm(np.cross(normals, cyl.axis), axis=1) > SIDE_SINE
    h, rho = cyl._local(p[side])
    if side.sum() < 20 or np.ptp(h) <= 0:
        return 0.0
    slope = np.polyfit(h, rho, 1)[0]
    return abs(float(slope)) * 2 * cyl.half_length


def fit_primitive(p: np.ndarray, revolution: bool = False) -> PrimitiveFit:
    """p: (N, 3) one view of an object (strays already removed), camera frame, metres -> the best
    of a sphere, cylinders about three first-guess axes and a box that explains the points
    (:data:`FIT_NOISE_FACTOR` and the constants after it); with ``revolution``, the best solid of
    revolution about the same axes that does instead where none of those does or it is much closer
    (:data:`REVOLUTION_GAIN`); or a fit whose shape is None."""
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
    if revolution:
        turned = [fit_revolution(p, normals, axis, scale) for axis in vec.T]
        rev, rev_res = best_of([r for r in turned if r is not None])
        if rev is not None and (best is None or rev_res < REVOLUTION_GAIN * best_res):
            best, best_res = rev, rev_res
    return PrimitiveFit(best, float(best_res) if best is not None else float("nan"), allowance, rough_m, tried)
