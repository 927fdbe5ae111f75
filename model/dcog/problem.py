"""One DCoG job as data: everything that stays fixed while the hands move, built once.

:func:`build_problem` indexes the object (its KD-tree, per-finger contact sets), places the initial
hands and fixes the hand's shape, so each iteration skins the mesh without the shape blend and
the joint regression. During the loop E_dcf reads each finger region at MANO's density (the
research code's; a farthest-point subset of the denser built-in hand), which makes its
nearest-neighbour queries several times fewer; the final energies and the ranking read every
vertex. E_pen reads the whole mesh throughout: at MANO's density object points between sparse
vertices read as behind the nearest one, and E_pen would push the hand off the object.

Frames and units: metres, DCoG's internal frame (centred at the cloud's centroid). A candidate's
posed vertex is v = R (v_art − pivot) + T with R = R0 exp(r), T = T0 + R0 δ (see
:mod:`model.dcog.objective`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch
from torch import Tensor

from ..geometry.farthest import farthest_point_ids
from ..hand.collision import hand_capsules
from ..hand.layer import HandLayer, SubsetSkinning
from ..hand.limits import angle_frames, joint_limits_deg
from ..hand.poses import pregrasp_pose
from ..hand.regions import HandRegions
from ..hand.topology import FINGERS
from .config import DCoGConfig
from .initialization import InitialHands, initial_hands
from .proximity import ObjectIndex, neighbour_table
from .scene import SceneTerms

#: With a scene, initial placements are drawn this many times over and the freest kept.
SCENE_OVERDRAW = 3

#: MANO's vertex count: the density E_dcf reads finger regions at during the loop.
MANO_VERTICES = 778


@dataclass(frozen=True)
class HandView:
    """The hand as one stage reads it: the skinning of every vertex and where each region lies.

    skin: fixed-shape skinning of all vertices (shared between views); tip_idx: (5, T) vertex ids
    of each finger's tip region (thumb..pinky), padded; tip_mask: (5, T) bool; finger_idx: (M,) the
    finger-region vertices E_dcf reads; net_idx: (H,) the classifier's vertices, or None.
    """

    skin: SubsetSkinning
    tip_idx: Tensor
    tip_mask: Tensor
    finger_idx: Tensor
    net_idx: Tensor | None

    @classmethod
    def of(
        cls, skin: SubsetSkinning, regions: HandRegions, finger_ids: np.ndarray, net_ids: np.ndarray | None
    ) -> HandView:
        dev = skin.v_shaped.device
        tips = [regions.tips[f] for f in FINGERS]
        T = max(len(t) for t in tips)
        tip_idx = np.zeros((5, T), dtype=np.int64)
        tip_mask = np.zeros((5, T), dtype=bool)
        for c, t in enumerate(tips):
            tip_idx[c, : len(t)] = t
            tip_mask[c, : len(t)] = True
        net = None if net_ids is None else torch.as_tensor(np.asarray(net_ids), device=dev)
        return cls(
            skin,
            torch.as_tensor(tip_idx, device=dev),
            torch.as_tensor(tip_mask, device=dev),
            torch.as_tensor(np.asarray(finger_ids), device=dev),
            net,
        )


def loop_finger_ids(layer: HandLayer, regions: HandRegions) -> np.ndarray:
    """E_dcf's vertices in the loop: each finger region as a farthest-point subset as dense as
    MANO's 778-vertex mesh (the whole region on MANO itself)."""
    rest = np.asarray(layer.asset.v_template, dtype=np.float64)
    out = []
    for f in FINGERS:
        ids = np.asarray(regions.fingers[f], dtype=np.int64)
        n = int(np.ceil(len(ids) * min(1.0, MANO_VERTICES / layer.num_vertices)))
        out.append(np.sort(ids[farthest_point_ids(rest[ids], min(n, len(ids)))]))
    return np.concatenate(out)


@dataclass(frozen=True)
class DCoGProblem:
    """Everything fixed during one job.

    obj: the object index; loop / full: the hand as the iterations read it and as the final
    scoring does;
    finger_weights: (5,); frames (15, 3, 3) and limits (15, 3, 2) radians of the joint-limit term;
    pose0: (45,) the pregrasp articulation every candidate starts from; R0: (B, 3, 3), T0: (B, 3)
    and pivot: (3,) the initial placements (metres); neighbours: (V, D) the mesh's one-ring table
    E_pen's nearest vertices walk over; scene: the support plane and camera terms, or None.
    """

    obj: ObjectIndex
    loop: HandView
    full: HandView
    finger_weights: Tensor
    frames: Tensor
    limits: Tensor
    pose0: Tensor
    R0: Tensor
    T0: Tensor
    pivot: Tensor
    neighbours: Tensor
    scene: SceneTerms | None = None
    #: The hand's capsules for E_limit's collision part (:mod:`model.hand.collision`): (2C, K)
    #: end-point vertex ids and (2C, K) weights, (C,) radii, (P, 2) colliding pairs; None when the
    #: collision weight is 0.
    capsules: tuple[Tensor, Tensor, Tensor, Tensor] | None = None

    @property
    def directions(self) -> int:
        return int(self.R0.shape[0])


def build_problem(
    layer: HandLayer,
    regions: HandRegions,
    points: np.ndarray,
    labels: np.ndarray,
    config: DCoGConfig,
    net_ids: np.ndarray | None = None,
    scene: SceneTerms | None = None,
) -> DCoGProblem:
    """points: (N, 3) float, metres, internal frame (centred); labels: (N,) int64 validated contact
    map; net_ids: the hand vertex ids E_net reads (None without it); scene: its terms in this
    frame, or None. The layer's dtype and device are used throughout."""
    dtype, device = layer.v_template.dtype, layer.v_template.device
    asset = layer.asset
    obj = ObjectIndex.build(points, labels, dtype, device)
    pose0 = pregrasp_pose(asset)
    with torch.no_grad():
        art = layer(hand_pose=torch.as_tensor(pose0, dtype=dtype, device=device)[None], return_normals=False)
    rest = art.vertices[0].cpu().numpy()

    def place(directions: int) -> InitialHands:
        return initial_hands(
            points,
            labels,
            rest,
            art.joints[0].cpu().numpy(),
            regions.fingers["middle"],
            int(asset.tip_vertex_ids[FINGERS.index("thumb")]),
            directions,
            config.approach_offset_m,
        )

    init = place(config.directions) if scene is None else _free_start(place, config.directions, rest, scene)

    per_hand = _per_hand(layer)

    def t(a, dt=dtype):
        return torch.as_tensor(np.asarray(a), dtype=dt, device=device)

    return DCoGProblem(
        obj=obj,
        loop=HandView.of(per_hand.skin, regions, loop_finger_ids(layer, regions), net_ids),
        full=HandView.of(per_hand.skin, regions, np.concatenate([regions.fingers[f] for f in FINGERS]), net_ids),
        finger_weights=t(config.finger_weights),
        frames=t(angle_frames(asset.rest_joints())),
        limits=t(np.deg2rad(joint_limits_deg())),
        pose0=t(pose0),
        R0=t(init.R0),
        T0=t(init.T0),
        pivot=t(init.pivot),
        neighbours=per_hand.neighbours,
        scene=scene,
        capsules=_capsules(layer) if config.weights.collision > 0 else None,
    )


def _capsules(layer: HandLayer) -> tuple[Tensor, Tensor, Tensor, Tensor]:
    c = hand_capsules(layer.asset)
    ids, w = c.sparse_ends()
    dtype, device = layer.v_template.dtype, layer.v_template.device
    return (
        torch.as_tensor(ids, device=device),
        torch.as_tensor(w, dtype=dtype, device=device),
        torch.as_tensor(c.radii, dtype=dtype, device=device),
        torch.as_tensor(c.pairs, device=device),
    )


def _free_start(place, directions: int, rest: np.ndarray, scene: SceneTerms) -> InitialHands:
    """The ``directions`` initial placements, of SCENE_OVERDRAW x as many, that the scene leaves
    freest (the lowest E_scene of the pregrasp hand). Every SCENE_OVERDRAW-th of the finer spread
    is the usual spread, so where the scene blocks nothing the usual placements are kept.
    place(n) -> n placements; rest: (V, 3) the pregrasp hand's vertices."""
    many = place(SCENE_OVERDRAW * directions)
    like = scene.like
    v = np.einsum("bij,vj->bvi", many.R0, rest - many.pivot) + many.T0[:, None]
    cost = scene.energy(torch.as_tensor(v, dtype=like.dtype, device=like.device)).cpu().numpy()
    blocked = cost > 1e-9

    def order(i: int):
        return (bool(blocked[i]), float(cost[i]) if blocked[i] else 0.0, i % SCENE_OVERDRAW != 0, i)

    keep = np.sort(np.asarray(sorted(range(len(cost)), key=order)[:directions]))
    return InitialHands(many.R0[keep], many.T0[keep], many.pivot, many.approach[keep])


@dataclass(frozen=True)
class _PerHand:
    """What depends only on the hand model, device and dtype (not on the regions, which a caller may
    replace): computed once, shared by every job."""

    skin: SubsetSkinning
    neighbours: Tensor


def _per_hand(layer: HandLayer) -> _PerHand:
    key = (layer.hash, str(layer.v_template.device), str(layer.v_template.dtype))
    if key not in _PER_HAND:
        _PER_HAND[key] = _PerHand(
            layer.subset(np.arange(layer.num_vertices)),
            torch.as_tensor(neighbour_table(layer.asset.faces, layer.num_vertices), device=layer.v_template.device),
        )
    return _PER_HAND[key]


_PER_HAND: dict[tuple[str, str, str], _PerHand] = {}
