"""The hand as capsules along its bones, so that DCoG can keep one part of the hand out of another.

A grasp whose fingertips sink into the palm, or whose fingers cross, is no grasp a person makes
(a finger is about 16 mm thick; :mod:`model.hand.self_contact` measures the depth on the mesh).
That test is too slow for an optimiser's loop, so the hand is also modelled as capsules: one
along each phalanx and along each palm metacarpal (wrist to knuckle), their end points fixed
linear combinations of the mesh's vertices (the joint regressor; the tip vertex ends each finger),
so they move with any pose. Each capsule's radius is a share (:data:`RADIUS_SHARE`) of the median
distance from its bone to the vertices that bone carries in the rest pose, so parts that merely
touch cost little.

Pairs that collide: phalanges of two different fingers, and the middle and distal phalanges of
any finger with the palm. A finger's own segments, and the thumb's base against the palm, are
joined by the anatomy and never count.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np
import torch
from torch import Tensor

from .asset import HandAsset
from .topology import FINGER_JOINTS, FINGERS

#: Radii are this share of the bone's median skin distance: touching skin is not a collision.
RADIUS_SHARE = 1.0
#: The palm's bones: wrist to each long finger's knuckle.
PALM_FINGERS = ("index", "middle", "ring", "pinky")


@dataclass(frozen=True)
class HandCapsules:
    """ends_from_vertices: (2C, V) float, capsule C's end points are rows 2c and 2c + 1 of this @
    vertices; radii: (C,) metres; pairs: (P, 2) int64, the capsule pairs that may not overlap;
    part: (C,) names, "<finger>/<k>" for phalanx k (1..3) or "palm/<finger>"."""

    ends_from_vertices: np.ndarray
    radii: np.ndarray
    pairs: np.ndarray
    part: tuple[str, ...]

    def ends(self, vertices: Tensor) -> Tensor:
        """vertices: (B, V, 3) -> (B, C, 2, 3) each capsule's two end points."""
        ids, w = self.sparse_ends()
        ids, w = (
            torch.as_tensor(ids, device=vertices.device),
            torch.as_tensor(w, dtype=vertices.dtype, device=vertices.device),
        )
        return end_points(vertices, ids, w)

    def sparse_ends(self, keep: int = 4) -> tuple[np.ndarray, np.ndarray]:
        """((2C, keep) vertex ids, (2C, keep) weights summing to 1): each end point from its
        ``keep`` largest regressor weights (the regressor's tail moves it by micrometres)."""
        W = self.ends_from_vertices
        ids = np.argsort(-np.abs(W), axis=1)[:, :keep]
        w = np.take_along_axis(W, ids, 1)
        return ids, w / w.sum(1, keepdims=True)


def _bones(asset: HandAsset) -> list[tuple[str, np.ndarray, np.ndarray, int]]:
    """(part, start (V,) weights, end (V,) weights, joint carrying the skin) per bone."""
    J = np.asarray(asset.J_regressor, dtype=np.float64)
    V = J.shape[1]

    def tip(f: str) -> np.ndarray:
        w = np.zeros(V)
        w[int(asset.tip_vertex_ids[FINGERS.index(f)])] = 1.0
        return w

    bones = []
    for f in FINGERS:
        j = FINGER_JOINTS[f]
        ends = [J[j[0]], J[j[1]], J[j[2]], tip(f)]
        for k in range(3):
            bones.append((f"{f}/{k + 1}", ends[k], ends[k + 1], j[k]))
    for f in PALM_FINGERS:
        bones.append((f"palm/{f}", J[0], J[FINGER_JOINTS[f][0]], 0))
    return bones


def _collides(a: str, b: str) -> bool:
    fa, ka = a.split("/")
    fb, kb = b.split("/")
    if fa == fb:
        return False
    if fa == "palm" or fb == "palm":
        finger, k = (fb, kb) if fa == "palm" else (fa, ka)
        return finger != "palm" and k in ("2", "3")
    return True


@lru_cache(maxsize=8)
def hand_capsules(asset: HandAsset) -> HandCapsules:
    """The capsule model of a MANO-format hand (see the module doc), measured on its rest mesh
    (once per asset: every DCoG job of a worker reads the same one)."""
    v = np.asarray(asset.v_template, dtype=np.float64)
    dominant = np.asarray(asset.weights).argmax(1)
    rows, radii, parts = [], [], []
    for part, w0, w1, joint in _bones(asset):
        a, b = w0 @ v, w1 @ v
        axis = b - a
        skin = v[dominant == joint]
        t = np.clip(((skin - a) @ axis) / (axis @ axis), 0, 1)
        dist = np.linalg.norm(skin - (a + t[:, None] * axis), axis=1)
        if part.startswith("palm/"):
            # The wrist joint carries the whole palm: its thickness, not its breadth, is the radius.
            normal = np.cross(v[dominant == 0].mean(0) - a, axis)
            dist = np.abs((skin - a) @ (normal / np.linalg.norm(normal)))
        rows += [w0, w1]
        radii.append(RADIUS_SHARE * float(np.median(dist)))
        parts.append(part)
    C = len(parts)
    pairs = np.array([(i, j) for i in range(C) for j in range(i + 1, C) if _collides(parts[i], parts[j])])
    return HandCapsules(np.stack(rows), np.asarray(radii), pairs.astype(np.int64), tuple(parts))


def end_points(vertices: Tensor, ids: Tensor, weights: Tensor) -> Tensor:
    """vertices: (B, V, 3); ids, weights: (2C, K) from :meth:`HandCapsules.sparse_ends` -> (B, C, 2, 3)."""
    e = (vertices[:, ids] * weights[..., None]).sum(2)
    return e.reshape(e.shape[0], -1, 2, 3)


def segment_distance(p1: Tensor, q1: Tensor, p2: Tensor, q2: Tensor, eps: float = 1e-12) -> Tensor:
    """Shortest distance between segments p1-q1 and p2-q2, each (..., 3) -> (...)
    (Ericson, Real-Time Collision Detection, 5.1.9: the closest parameters clamped to [0, 1])."""
    gap = _closest(p1, q1, p2, q2, eps)[2]
    return (gap * gap).sum(-1).clamp_min(eps).sqrt()


def capsule_overlap(ends: Tensor, radii: Tensor, pairs: Tensor) -> Tensor:
    """ends: (B, C, 2, 3); radii: (C,); pairs: (P, 2) -> (B, P) how far each pair of capsules
    overlaps, metres (0 apart)."""
    a, b = ends[:, pairs[:, 0]], ends[:, pairs[:, 1]]
    d = segment_distance(a[..., 0, :], a[..., 1, :], b[..., 0, :], b[..., 1, :])
    return torch.relu(radii[pairs[:, 0]] + radii[pairs[:, 1]] - d)


class _CapsuleEnergy(torch.autograd.Function):
    """Σ over pairs of overlap², with its gradient computed in the forward pass (see
    :func:`capsule_energy`)."""

    @staticmethod
    def forward(ctx, vertices: Tensor, ids: Tensor, weights: Tensor, radii: Tensor, pairs: Tensor) -> Tensor:
        with torch.no_grad():
            B, V, _ = vertices.shape
            ends = end_points(vertices, ids, weights)  # (B, C, 2, 3)
            a, b = ends[:, pairs[:, 0]], ends[:, pairs[:, 1]]
            p1, q1, p2, q2 = a[..., 0, :], a[..., 1, :], b[..., 0, :], b[..., 1, :]
            s, t, gap = _closest(p1, q1, p2, q2)
            d = (gap * gap).sum(-1).clamp_min(1e-12).sqrt()
            overlap = torch.relu(radii[pairs[:, 0]] + radii[pairs[:, 1]] - d)  # (B, P)
            energy = (overlap * overlap).sum(1)
            g = (-2.0 * overlap / d)[..., None] * gap  # ∂E/∂(closest point on the first segment)
            s, t = s[..., None], t[..., None]
            grad_ends = torch.zeros_like(ends)
            grad_ends.index_add_(1, pairs[:, 0], torch.stack([(1 - s) * g, s * g], 2))
            grad_ends.index_add_(1, pairs[:, 1], torch.stack([-(1 - t) * g, -t * g], 2))
            flat = grad_ends.reshape(B, -1, 1, 3) * weights[None, ..., None]  # (B, 2C, K, 3)
            grad_v = torch.zeros_like(vertices).index_add_(1, ids.reshape(-1), flat.reshape(B, -1, 3))
        ctx.save_for_backward(grad_v)
        return energy

    @staticmethod
    def backward(ctx, grad_energy: Tensor):
        (grad_v,) = ctx.saved_tensors
        return grad_v * grad_energy[:, None, None], None, None, None, None


def capsule_energy(vertices: Tensor, ids: Tensor, weights: Tensor, radii: Tensor, pairs: Tensor) -> Tensor:
    """vertices: (B, V, 3) metres; ids, weights: (2C, K) from :meth:`HandCapsules.sparse_ends`;
    radii: (C,); pairs: (P, 2) -> (B,) the sum over pairs of :func:`capsule_overlap`², m².

    The same value as the plain functions, as one autograd node whose gradient is computed
    alongside (about 25 small ops a step, which the autograd engine would otherwise replay one
    by one): the distance's gradient at the closest points (Danskin: the minimising segment
    parameters move nothing to first order), spread onto the segments' ends and from them onto
    the vertices that make each end."""
    return _CapsuleEnergy.apply(vertices, ids, weights, radii, pairs)


def _closest(p1: Tensor, q1: Tensor, p2: Tensor, q2: Tensor, eps: float = 1e-12) -> tuple[Tensor, Tensor, Tensor]:
    """(s, t, gap): the parameters of the closest points on segments p1-q1 and p2-q2 and the
    vector between those points, as :func:`segment_distance` finds them."""
    d1, d2, r = q1 - p1, q2 - p2, p1 - p2
    a, e, f = (d1 * d1).sum(-1), (d2 * d2).sum(-1), (d2 * r).sum(-1)
    b, c = (d1 * d2).sum(-1), (d1 * r).sum(-1)
    denom = (a * e - b * b).clamp_min(eps)
    s = ((b * f - c * e) / denom).clamp(0, 1)
    t = (b * s + f) / e.clamp_min(eps)
    s = torch.where(
        t < 0, (-c / a.clamp_min(eps)).clamp(0, 1), torch.where(t > 1, ((b - c) / a.clamp_min(eps)).clamp(0, 1), s)
    )
    t = t.clamp(0, 1)
    return s, t, (p1 + s[..., None] * d1) - (p2 + t[..., None] * d2)
