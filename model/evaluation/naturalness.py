"""Grasp naturalness: what the paper's protocol does not see.

The protocol's static simulation (friction 3) rewards grasps no person would make: a flat palm
pressed on a side, an object resting on an open palm, fingers crossed into each other. These pure
functions measure such grasps without a user study, from a posed MANO-format hand and the object's
surface: the hand's self-penetration, each joint's excess over the human range of motion, a state
per finger (touching, curled or sticking out), palm contact, a flat-hand test and thumb opposition,
combined into one verdict (:func:`naturalness`; the rule is in its docstring). Every threshold is
in :class:`NaturalnessConfig`; :func:`naturalness_from_mano` computes it from MANO parameters and
an object mesh in one call; :func:`summarize_naturalness` gives the rates over many grasps.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from functools import lru_cache
from typing import TYPE_CHECKING, Any

import numpy as np
import torch

from ..errors import InputError
from ..geometry.closure import boundary_loops
from ..geometry.distance import closest_points_on_triangles
from ..geometry.mesh import vertex_normals
from ..geometry.winding import winding_numbers
from ..hand.asset import HandAsset
from ..hand.limits import AXES, angle_frames, joint_limits_deg, palmar_normal, to_anatomical
from ..hand.mirror import mirror_asset, mirror_axis_angle, mirror_points
from ..hand.regions import HandRegions, hand_regions
from ..hand.self_contact import NUDGE_M, SelfPenetration
from ..hand.topology import FINGER_JOINTS, FINGERS, JOINT_NAMES
from .meshes import clean_object_mesh, prepare_hand_mesh

if TYPE_CHECKING:
    from ..dcog.generate import ManoParams


@dataclass(frozen=True)
class NaturalnessConfig:
    """Every threshold of :func:`naturalness` (lengths mm, angles degrees)."""

    #: A pad/palmar vertex this close to the object surface touches it: skin deforms a few mm.
    contact_mm: float = 5.0
    #: A vertex on the inner side of the nearest surface sample counts as touching up to this
    #: depth; deeper, the sign from one sample's normal is no longer trusted (thin parts, scans).
    inside_max_mm: float = 30.0
    #: A finger not touching is curled when its three flexions add up to more than this, else it
    #: sticks out; DCoG's slightly flexed start pose (35 degrees) still sticks out.
    curled_flexion_deg: float = 45.0
    #: A touching finger bends around the object when its flexions add up to more than this.
    wrap_flexion_deg: float = 45.0
    #: Deeper self-penetration is a crossing: a clean curl gives 0 mm, a finger is about 16 mm thick.
    self_penetration_max_mm: float = 3.0
    #: Larger excess is out of range: the limits are population means and the angles approximate
    #: Euler angles for combined rotations, so a few degrees over is noise.
    joint_excess_max_deg: float = 10.0
    #: Thumb and finger are opposed when their contact normals are within this of antiparallel.
    opposition_max_angle_deg: float = 60.0
    #: At most this many fingers may stick out of a natural grasp (a pinch may leave one).
    max_out_fingers: int = 1
    #: Palm vertices: dominated by the wrist joint, their rest normal within this of the palm normal.
    palm_max_angle_deg: float = 50.0
    #: :func:`naturalness_from_mano` samples the object this densely: the nearest sample then lies
    #: within about 1 mm of any surface point, well below contact_mm.
    sample_spacing_mm: float = 2.0
    #: ... with at least / at most this many points (small objects / a 20 cm box at 2 mm).
    min_samples: int = 2048
    max_samples: int = 60000

    def __post_init__(self) -> None:
        for name, value in asdict(self).items():
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0):
                raise InputError(f"NaturalnessConfig.{name} must be a finite number >= 0, got {value!r}", name)
        if self.min_samples < 1 or self.max_samples < self.min_samples:
            raise InputError("NaturalnessConfig needs 1 <= min_samples <= max_samples", "max_samples")


@dataclass(frozen=True)
class FingerState:
    """One finger: state ("touching", "curled" or "out"); distance_mm: its nearest pad/palmar
    vertex to the object surface (0 inside it); tip_distance_mm: the same for the fingertip pad;
    flexion_deg: the sum of its three joints' flexion angles, degrees."""

    finger: str
    state: str
    distance_mm: float
    tip_distance_mm: float
    flexion_deg: float


@dataclass(frozen=True)
class Naturalness:
    """One grasp's naturalness (see :func:`naturalness` for the verdict's rule).

    self_penetration_mm: the deepest crossing, mm: skin inside a part of the hand that is not its
    own segment or the next one across a joint (a finger through another finger or the palm);
    fold_mm: the deepest fold, skin inside the next segment across a flexed joint, which
    :func:`crossing_and_fold` tells apart and the verdict does not count; joint_excess_deg:
    the largest amount (degrees, >= 0) any joint angle lies outside its range, at joint
    ``joint_excess_joint`` (a MANO joint name, "" when none) along ``joint_excess_axis``
    (flexion, abduction or twist); fingers: thumb..pinky; palm_contact / palm_distance_mm: the
    palm's nearest vertex to the object; flat_hand: the palm carries the object with at most one
    finger bent around it; thumb_opposed / opposed_to: the fingers whose contact the thumb's faces;
    natural: no reason against it; reasons: why not, one line each; config: the thresholds used.
    """

    self_penetration_mm: float
    fold_mm: float
    joint_excess_deg: float
    joint_excess_joint: str
    joint_excess_axis: str
    fingers: tuple[FingerState, ...]
    palm_contact: bool
    palm_distance_mm: float
    flat_hand: bool
    thumb_opposed: bool
    opposed_to: tuple[str, ...]
    natural: bool
    reasons: tuple[str, ...]
    config: NaturalnessConfig

    @property
    def touching(self) -> tuple[str, ...]:
        """Names of the touching fingers, thumb first."""
        return tuple(f.finger for f in self.fingers if f.state == "touching")

    def finger(self, name: str) -> FingerState:
        return self.fingers[FINGERS.index(name)]

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready: every field, fingers keyed by name, plus ``touching_fingers`` (a count)."""
        d = asdict(self)
        d["fingers"] = {f.finger: {k: v for k, v in asdict(f).items() if k != "finger"} for f in self.fingers}
        d["opposed_to"] = list(self.opposed_to)
        d["reasons"] = list(self.reasons)
        d["touching_fingers"] = len(self.touching)
        return d


# --- self-penetration: the winding-number test of model.hand.self_contact, made fast ----------------

#: Faces are grouped in cubes of this side (metres) for the far field of the winding number ...
_CLUSTER_CELL_M = 0.02
#: ... and a group further than this many of its radii from a point counts as one dipole.
_FAR_RADII = 2.0
#: Points whose approximate winding number lies this close to 0.5 are recomputed exactly.
_EXACT_BAND = 0.2


def fast_winding_numbers(points: np.ndarray, vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Winding numbers (N,) of points (N, 3) for a closed mesh (vertices (V, 3), faces (F, 3)
    outward), metres, as :func:`winding_numbers` but with groups of faces far from a point as one
    dipole each (Barill et al. 2018, first order): within about 0.05 of the exact value on posed
    hands, and exact where it comes out within 0.2 of 0.5, so ``> 0.5`` decides as the exact test.
    Meant for hand-sized meshes: it holds an (N, groups) table."""
    tri = vertices[faces]
    centre = tri.mean(1)
    _, label = np.unique(np.floor(centre / _CLUSTER_CELL_M).astype(np.int64), axis=0, return_inverse=True)
    label = label.reshape(-1)
    n = int(label.max()) + 1
    area_vec = 0.5 * np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    area = np.linalg.norm(area_vec, axis=1)
    dipole = np.stack([np.bincount(label, area_vec[:, k], n) for k in range(3)], 1)
    mass = np.maximum(np.bincount(label, area, n), 1e-30)
    middle = np.stack([np.bincount(label, area * centre[:, k], n) for k in range(3)], 1) / mass[:, None]
    radius = np.zeros(n)
    np.maximum.at(radius, label, np.linalg.norm(tri - middle[label][:, None], axis=2).max(1))
    offset = middle[None] - points[:, None]  # (N, C, 3)
    dist = np.sqrt((offset**2).sum(2))
    far = dist > _FAR_RADII * radius[None]
    out = np.where(far, (offset * dipole[None]).sum(2) / np.maximum(dist, 1e-12) ** 3, 0.0).sum(1) / (4 * np.pi)
    order = np.argsort(label, kind="stable")
    bounds = np.searchsorted(label[order], np.arange(n + 1))
    for c in range(n):
        near = np.flatnonzero(~far[:, c])
        if len(near):
            used, local = np.unique(faces[order[bounds[c] : bounds[c + 1]]], return_inverse=True)
            out[near] += winding_numbers(points[near], vertices[used], local.reshape(-1, 3))
    unsure = np.flatnonzero(np.abs(out - 0.5) < _EXACT_BAND)
    if len(unsure):
        out[unsure] = winding_numbers(points[unsure], vertices, faces)
    return out


def _two_ring(faces: np.ndarray, num_vertices: int):
    """(V, V) sparse bool: each vertex's two-ring neighbourhood, itself included."""
    import scipy.sparse as sp

    e = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    one = sp.coo_matrix((np.ones(len(e)), (e[:, 0], e[:, 1])), shape=(num_vertices, num_vertices)).tocsr()
    one = ((one + one.T + sp.identity(num_vertices, format="csr")) > 0).astype(np.float64)
    return (one @ one) > 0


def _depths(
    vertices: np.ndarray, faces: np.ndarray, inside: np.ndarray, chunk: int = 128
) -> tuple[np.ndarray, np.ndarray]:
    """((K,) distance of each inside vertex (K,) to the nearest face outside its two-ring, (K,)
    that face's index), as :func:`model.hand.self_contact.self_penetration` measures it, with
    only the faces that can be nearest: those with a corner within (nearest corner of a far face)
    + (their longest edge)."""
    rings = _two_ring(faces, len(vertices))
    tri = vertices[faces]
    edge = np.sqrt(((tri - np.roll(tri, 1, axis=1)) ** 2).sum(2)).max(1)  # (F,)
    out = np.full(len(inside), np.inf)
    nearest = np.zeros(len(inside), dtype=np.int64)
    for s in range(0, len(inside), chunk):
        ids = inside[s : s + chunk]
        far = ~rings[ids].toarray()[:, faces].any(2)  # (k, F)
        p = vertices[ids]
        corner = np.sqrt(((p[:, None] - vertices[None]) ** 2).sum(2))[:, faces].min(2)  # (k, F)
        bound = np.where(far, corner, np.inf).min(1)
        k, f = np.nonzero(far & (corner <= bound[:, None] + edge[None]))
        cp = closest_points_on_triangles(p[k], tri[f, 0], tri[f, 1], tri[f, 2])
        dist = np.sqrt(((cp - p[k]) ** 2).sum(1))
        order = np.lexsort((dist, k))
        first = order[np.r_[True, k[order][1:] != k[order][:-1]]]
        out[s + k[first]] = dist[first]
        nearest[s + k[first]] = f[first]
    return out, nearest


def fast_self_penetration(vertices: np.ndarray, faces: np.ndarray, normals: np.ndarray) -> SelfPenetration:
    """:func:`model.hand.self_contact.self_penetration` (two rings), the same numbers sooner.

    vertices, normals: (V, 3) metres / unit; faces: (F, 3) outward-oriented, closed.
    """
    v = np.asarray(vertices, dtype=np.float64)
    f = np.asarray(faces, dtype=np.int64)
    w = fast_winding_numbers(v + NUDGE_M * np.asarray(normals, dtype=np.float64), v, f)
    inside = np.flatnonzero(w > 0.5)
    d = _depths(v, f, inside)[0] if len(inside) else np.zeros(1)
    return SelfPenetration(len(inside), len(inside) / len(v), float(d.max()), float(d.mean()))


def sunk_skin(
    vertices: np.ndarray, faces: np.ndarray, normals: np.ndarray, part: np.ndarray, parents: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The hand's skin inside the hand, each vertex's depth and what encloses it -> ((K,) vertex
    ids, (K,) depths in metres, (K,) True where it is a fold).

    vertices, normals: (V, 3) metres / unit; faces: (F, 3) closed, outward; part: (V,) the joint
    that carries each vertex (0 the palm); parents: (J,) the joint tree. A vertex inside the
    hand (:func:`fast_self_penetration`'s test and depth) whose nearest far face belongs to a part
    that is not its own, its parent or its child is a crossing: a finger through another finger,
    a fingertip into the palm. Otherwise it is a fold: the skin on the palmar side of a flexed
    joint sinking into the next segment, which linear blend skinning without pose correctives
    does at any deep flexion (a fist in range folds 7.6 mm, docs/hand-models.md)."""
    v = np.asarray(vertices, dtype=np.float64)
    f = np.asarray(faces, dtype=np.int64)
    w = fast_winding_numbers(v + NUDGE_M * np.asarray(normals, dtype=np.float64), v, f)
    inside = np.flatnonzero(w > 0.5)
    if not len(inside):
        return inside, np.zeros(0), np.zeros(0, dtype=bool)
    depth, face = _depths(v, f, inside)
    corners = f[face]  # (K, 3): the enclosing part is that of the face's corner nearest the vertex
    near = corners[np.arange(len(inside)), np.argmin(((v[corners] - v[inside, None]) ** 2).sum(2), 1)]
    a, b = part[inside], part[near]
    return inside, depth, (a == b) | (parents[a] == b) | (parents[b] == a)


def crossing_and_fold(
    vertices: np.ndarray, faces: np.ndarray, normals: np.ndarray, part: np.ndarray, parents: np.ndarray
) -> tuple[float, float]:
    """(the deepest crossing, the deepest fold), metres, of :func:`sunk_skin` (0 where none)."""
    _, depth, fold = sunk_skin(vertices, faces, normals, part, parents)
    return (
        float(depth[~fold].max()) if (~fold).any() else 0.0,
        float(depth[fold].max()) if fold.any() else 0.0,
    )


# --- the measures --------------------------------------------------------------------------------


def _as_array(x: Any, shape: tuple[int | None, ...], field: str) -> np.ndarray:
    try:
        a = np.asarray(x, dtype=np.float64)
    except (TypeError, ValueError):
        raise InputError(f"{field} must be numeric", field) from None
    if a.ndim != len(shape) or any(s is not None and s != n for s, n in zip(shape, a.shape, strict=True)):
        want = "(" + ", ".join("N" if s is None else str(s) for s in shape) + ")"
        raise InputError(f"{field} must be {want}, got {a.shape}", field)
    if not np.all(np.isfinite(a)):
        raise InputError(f"{field} contains NaN or Inf", field)
    return a


def joint_excess(hand_pose: np.ndarray, asset: HandAsset) -> tuple[np.ndarray, np.ndarray]:
    """(angles (15, 3), excess (15, 3)) in degrees for joints 1..15 (MANO order) along AXES
    (flexion, abduction, twist): the anatomical angles of hand_pose (45,) absolute axis-angle
    (flat-hand convention) and how far each lies outside :func:`joint_limits_deg` (0 inside)."""
    frames = torch.as_tensor(angle_frames(asset.rest_joints()))
    pose = torch.as_tensor(np.asarray(hand_pose, dtype=np.float64).reshape(1, 45))
    angles = np.rad2deg(to_anatomical(pose, frames)[0].numpy())
    limits = joint_limits_deg()
    return angles, np.maximum(np.maximum(limits[..., 0] - angles, angles - limits[..., 1]), 0.0)


@lru_cache(maxsize=8)
def palm_vertex_ids(asset: HandAsset, max_angle_deg: float = 50.0) -> np.ndarray:
    """(P,) int64 the palm: vertices the wrist joint dominates whose rest normal lies within
    max_angle_deg of the palm's palmar normal."""
    normals = vertex_normals(asset.v_template, asset.faces)
    palmar = normals @ palmar_normal(asset.rest_joints()) > np.cos(np.deg2rad(max_angle_deg))
    return np.flatnonzero((asset.weights.argmax(1) == 0) & palmar)


def surface_distance_mm(
    points: np.ndarray, object_points: np.ndarray, object_normals: np.ndarray | None, inside_max_mm: float
) -> np.ndarray:
    """(M,) mm from points (M, 3) metres to the object surface sampled as object_points (N, 3)
    metres: the nearest sample's distance, 0 where the point lies on the inner side of that
    sample's normal (N, 3) no deeper than inside_max_mm."""
    from scipy.spatial import cKDTree

    d, i = cKDTree(object_points).query(points)
    d = d * 1e3
    if object_normals is not None:
        inner = ((points - object_points[i]) * object_normals[i]).sum(1) < 0
        d = np.where(inner & (d <= inside_max_mm), 0.0, d)
    return d


def _finger_states(
    dist: np.ndarray, angles: np.ndarray, regions: HandRegions, config: NaturalnessConfig
) -> tuple[FingerState, ...]:
    """Each finger's state from the hand's distances to the object (V,) mm and its joint angles
    (15, 3) degrees: touching within contact_mm, else curled beyond curled_flexion_deg, else out."""
    out = []
    for f in FINGERS:
        d = float(dist[np.union1d(regions.tips[f], regions.fingers[f])].min())
        flexion = float(sum(angles[j - 1, 0] for j in FINGER_JOINTS[f]))
        state = "touching" if d <= config.contact_mm else "curled" if flexion > config.curled_flexion_deg else "out"
        out.append(FingerState(f, state, d, float(dist[regions.tips[f]].min()), flexion))
    return tuple(out)


def _contact_frame(ids: np.ndarray, dist: np.ndarray, vertices: np.ndarray, normals: np.ndarray, limit: float):
    """(mean point, unit mean normal) of the vertices ids whose distance is within limit."""
    touch = ids[dist[ids] <= limit]
    n = normals[touch].sum(0)
    return vertices[touch].mean(0), n / max(float(np.linalg.norm(n)), 1e-12)


def _opposed_to(
    states: dict[str, str],
    regions: HandRegions,
    dist: np.ndarray,
    vertices: np.ndarray,
    normals: np.ndarray,
    config: NaturalnessConfig,
) -> tuple[str, ...]:
    """Touching fingers whose contact the thumb's faces: the mean hand normals over the two contacts
    are within opposition_max_angle_deg of antiparallel and each points towards the other contact.
    The hand's normals, not the object's, decide: they are always outward, scans' often are not."""
    if states["thumb"] != "touching":
        return ()
    ids = {f: np.union1d(regions.tips[f], regions.fingers[f]) for f in FINGERS}
    c_t, n_t = _contact_frame(ids["thumb"], dist, vertices, normals, config.contact_mm)
    cos_max = np.cos(np.deg2rad(config.opposition_max_angle_deg))
    out = []
    for f in FINGERS[1:]:
        if states[f] != "touching":
            continue
        c_f, n_f = _contact_frame(ids[f], dist, vertices, normals, config.contact_mm)
        if -(n_t @ n_f) >= cos_max and n_t @ (c_f - c_t) > 0 and n_f @ (c_t - c_f) > 0:
            out.append(f)
    return tuple(out)


def _verdict(
    self_pen: float,
    excess: tuple[float, str, str],
    fingers: tuple[FingerState, ...],
    flat: bool,
    opposed: tuple[str, ...],
    config: NaturalnessConfig,
) -> tuple[str, ...]:
    """The reasons against naturalness (see :func:`naturalness`), one line each."""
    reasons = []
    if self_pen > config.self_penetration_max_mm:
        reasons.append(f"self-penetration {self_pen:.1f} mm > {config.self_penetration_max_mm:g} mm")
    if excess[0] > config.joint_excess_max_deg:
        reasons.append(
            f"joint {excess[1]} {excess[2]} {excess[0]:.0f} deg outside its range (> {config.joint_excess_max_deg:g})"
        )
    if flat:
        reasons.append("flat hand: the palm carries the object with at most one finger bent around it")
    touching = [f.finger for f in fingers if f.state == "touching"]
    if "thumb" not in touching or len(touching) < 2:
        reasons.append(f"touching: {', '.join(touching) or 'nothing'}; needs the thumb and another finger")
    elif not opposed:
        reasons.append("the thumb opposes no touching finger")
    out = [f.finger for f in fingers if f.state == "out"]
    if len(out) > config.max_out_fingers:
        reasons.append(f"{len(out)} fingers stick out ({', '.join(out)}; at most {config.max_out_fingers})")
    return tuple(reasons)


def naturalness(
    hand_vertices: np.ndarray,
    hand_normals: np.ndarray,
    hand_pose: np.ndarray,
    asset: HandAsset,
    regions: HandRegions,
    object_points: np.ndarray,
    object_normals: np.ndarray | None = None,
    config: NaturalnessConfig = NaturalnessConfig(),
) -> Naturalness:
    """How natural one grasp is.

    hand_vertices, hand_normals: (V, 3) the posed hand of ``asset``, metres / unit outward, in
    the object's frame; hand_pose: (45,) its absolute axis-angle articulation (flat-hand
    convention); regions: the asset's finger regions (:func:`model.hand.hand_regions`);
    object_points: (N, 3) metres, a dense sample of the object's surface (spacing well below
    ``config.contact_mm``); object_normals: (N, 3) their outward unit normals, or None (then a
    finger inside the object deeper than contact_mm does not touch it).

    Self-penetration is a crossing (:func:`crossing_and_fold`): skin sunk into the next segment
    across a flexed joint is the skinning's fold, reported as fold_mm but not held against the
    grasp. Per finger (its fingertip pad and palmar side): "touching" within contact_mm of the surface,
    else "curled" when its flexions add up to more than curled_flexion_deg, else "out". The palm
    touches within contact_mm; flat_hand = palm touching and at most one finger touching with
    more than wrap_flexion_deg of flexion. The rule: natural when

    * self-penetration <= self_penetration_max_mm (3), and
    * no joint angle more than joint_excess_max_deg (10) outside its range, and
    * not flat_hand, and
    * the thumb and at least one other finger touch, and the thumb opposes one of them, and
    * at most max_out_fingers (1) fingers stick out;

    each failed condition is one line of ``reasons``. ``asset`` must be a right hand (the joint
    frames and regions are a right hand's); :func:`naturalness_from_mano` mirrors a left one.
    """
    if asset.side != "right":
        raise InputError(f"naturalness needs a right hand, got a {asset.side} one: mirror the grasp first", "asset")
    v = _as_array(hand_vertices, (asset.num_vertices, 3), "hand_vertices")
    n = _as_array(hand_normals, (asset.num_vertices, 3), "hand_normals")
    pose = _as_array(hand_pose, (45,), "hand_pose")
    obj = _as_array(object_points, (None, 3), "object_points")
    if len(obj) == 0:
        raise InputError("object_points is empty", "object_points")
    obj_n = None if object_normals is None else _as_array(object_normals, (len(obj), 3), "object_normals")
    self_pen, fold = _hand_self_penetration_mm(v, n, asset)
    angles, excess = joint_excess(pose, asset)
    j, k = np.unravel_index(int(np.argmax(excess)), excess.shape)
    worst = (float(excess[j, k]), JOINT_NAMES[j + 1] if excess[j, k] > 0 else "", AXES[k] if excess[j, k] > 0 else "")
    dist = surface_distance_mm(v, obj, obj_n, config.inside_max_mm)
    fingers = _finger_states(dist, angles, regions, config)
    palm_d = float(dist[palm_vertex_ids(asset, config.palm_max_angle_deg)].min())
    palm = palm_d <= config.contact_mm
    wrapping = sum(s.state == "touching" and s.flexion_deg > config.wrap_flexion_deg for s in fingers)
    flat = palm and wrapping <= 1
    opposed = _opposed_to({s.finger: s.state for s in fingers}, regions, dist, v, n, config)
    reasons = _verdict(self_pen, worst, fingers, flat, opposed, config)
    return Naturalness(
        self_penetration_mm=self_pen,
        fold_mm=fold,
        joint_excess_deg=worst[0],
        joint_excess_joint=worst[1],
        joint_excess_axis=worst[2],
        fingers=fingers,
        palm_contact=palm,
        palm_distance_mm=palm_d,
        flat_hand=flat,
        thumb_opposed=bool(opposed),
        opposed_to=opposed,
        natural=not reasons,
        reasons=reasons,
        config=config,
    )


@lru_cache(maxsize=8)
def _closure(asset: HandAsset) -> tuple[np.ndarray, tuple[np.ndarray, ...]] | None:
    """(closed faces (F', 3), the open boundary loops the caps close, as vertex ids) of ``asset``'s
    mesh, found once on the rest hand: the caps are fans about each loop's centroid, appended in loop
    order (:func:`prepare_hand_mesh`). None when the mesh has coincident vertices to merge."""
    closed = prepare_hand_mesh(asset.v_template, asset.faces)
    if closed.merged_vertices:
        return None
    return closed.faces, tuple(np.asarray(loop) for loop in boundary_loops(asset.faces))


def closed_hand(vertices: np.ndarray, asset: HandAsset) -> tuple[np.ndarray, np.ndarray]:
    """The posed hand (V, 3) of ``asset`` closed for inside tests: ((V + L, 3), (F', 3)), exactly
    :func:`prepare_hand_mesh`'s mesh (its topology is computed once per asset)."""
    closure = _closure(asset)
    if closure is None:
        closed = prepare_hand_mesh(vertices, asset.faces)
        return closed.vertices, closed.faces
    faces, loops = closure
    caps = [vertices[loop].mean(0, keepdims=True) for loop in loops]
    return np.concatenate([vertices, *caps]), faces


def closed_hand_parts(
    vertices: np.ndarray, normals: np.ndarray, asset: HandAsset
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None:
    """The posed hand (V, 3) closed for inside tests, with what :func:`sunk_skin` reads: (vertices
    (V + L, 3), faces, normals (the caps' own from the mesh), part (V + L,): the joint carrying each
    vertex, a cap's that of its loop, parents (J,): the joint tree, the root its own parent). None
    when closing the mesh has to merge vertices, so that parts no longer line up."""
    closure = _closure(asset)
    if closure is None:
        return None
    cv, cf = closed_hand(vertices, asset)
    cn = np.concatenate([normals, vertex_normals(cv, cf)[len(vertices) :]]) if len(cv) > len(vertices) else normals
    part = np.asarray(asset.weights).argmax(1)
    part = np.concatenate([part, [part[loop[0]] for loop in closure[1]]]).astype(np.int64)
    parents = np.where(np.asarray(asset.parents) < 0, 0, np.asarray(asset.parents)).astype(np.int64)
    return cv, cf, cn, part, parents


def _hand_self_penetration_mm(vertices: np.ndarray, normals: np.ndarray, asset: HandAsset) -> tuple[float, float]:
    """(crossing, fold) of the posed hand, mm (:func:`crossing_and_fold` of :func:`closed_hand_parts`);
    where closing merged vertices, every self-penetration counts as a crossing."""
    closed = closed_hand_parts(vertices, normals, asset)
    if closed is None:
        cv, cf = closed_hand(vertices, asset)
        return fast_self_penetration(cv, cf, vertex_normals(cv, cf)).max_depth_m * 1e3, 0.0
    crossing, fold = crossing_and_fold(*closed)
    return crossing * 1e3, fold * 1e3


# --- one-line helpers ---------------------------------------------------------------------------


@lru_cache(maxsize=4)
def _layer(asset: HandAsset):
    from ..hand.layer import HandLayer

    return HandLayer(asset, dtype=torch.float64)


@lru_cache(maxsize=4)
def _mirrored(asset: HandAsset) -> HandAsset:
    return mirror_asset(asset)


def sample_object_surface(
    vertices: np.ndarray, faces: np.ndarray, config: NaturalnessConfig = NaturalnessConfig(), seed: int = 0
) -> tuple[np.ndarray, np.ndarray]:
    """(points (N, 3), outward unit normals (N, 3)) sampled uniformly by area from an object mesh
    (vertices (V, 3) metres, faces (F, 3)), cleaned first (:func:`clean_object_mesh`: a double-sided
    file's normals would point both ways); N from config.sample_spacing_mm, seeded."""
    import trimesh

    clean = clean_object_mesh(vertices, faces)
    mesh = trimesh.Trimesh(clean.vertices, clean.faces, process=False)
    count = int(np.clip(mesh.area / (config.sample_spacing_mm * 1e-3) ** 2, config.min_samples, config.max_samples))
    points, face = trimesh.sample.sample_surface(mesh, count, seed=seed)
    return np.asarray(points), np.asarray(mesh.face_normals[face])


def naturalness_from_mano(
    mano: ManoParams,
    asset: HandAsset,
    object_vertices: np.ndarray,
    object_faces: np.ndarray,
    config: NaturalnessConfig = NaturalnessConfig(),
    regions: HandRegions | None = None,
    seed: int = 0,
) -> Naturalness:
    """:func:`naturalness` of the hand ``asset`` posed by ``mano`` (global_orient (3,), hand_pose
    (45,) absolute axis-angle, betas (<= 10,), transl (3,) metres; in the object's frame) on the
    object mesh (vertices (V, 3) metres, faces (F, 3)), sampled with ``seed``; regions default to
    the asset's automatic ones. A left hand is measured as its mirror image, the right hand's grasp
    of the mirrored object (:mod:`model.hand.mirror`); its regions are then the right hand's."""
    arrays = {}
    for name, size in (("global_orient", (3,)), ("hand_pose", (45,)), ("betas", (None,)), ("transl", (3,))):
        arrays[name] = _as_array(getattr(mano, name), size, name)
    if asset.side == "left":
        asset = _mirrored(asset)
        for name in ("global_orient", "hand_pose"):
            arrays[name] = mirror_axis_angle(arrays[name])
        arrays["transl"] = mirror_points(arrays["transl"])
        object_vertices = mirror_points(object_vertices)
        object_faces = np.asarray(object_faces)[:, ::-1]
    params = {k: torch.as_tensor(a)[None] for k, a in arrays.items()}
    out = _layer(asset)(**params)
    points, normals = sample_object_surface(object_vertices, object_faces, config, seed)
    return naturalness(
        out.vertices[0].numpy(),
        out.normals[0].numpy(),
        params["hand_pose"][0].numpy(),
        asset,
        regions if regions is not None else hand_regions(asset),
        points,
        normals,
        config,
    )


def summarize_naturalness(results: Sequence[Naturalness]) -> dict[str, float | int]:
    """Rates over grasps, in percent: natural, flat hand, self-penetration above the config's
    limit, thumb opposed; the mean number of touching fingers; count. Empty input gives count 0
    and NaN rates."""
    n = len(results)

    def pct(flags: Sequence[bool]) -> float:
        return 100.0 * float(np.mean(flags)) if n else math.nan

    return {
        "count": n,
        "natural_pct": pct([r.natural for r in results]),
        "flat_hand_pct": pct([r.flat_hand for r in results]),
        "self_penetration_pct": pct([r.self_penetration_mm > r.config.self_penetration_max_mm for r in results]),
        "thumb_opposed_pct": pct([r.thumb_opposed for r in results]),
        "mean_touching_fingers": float(np.mean([len(r.touching) for r in results])) if n else math.nan,
    }
