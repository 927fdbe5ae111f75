"""DCoG's objective for posed candidate hands, as pure functions of tensors.

:func:`posed` turns the optimised parameters into hand vertices and normals; :func:`energies`
turns those into every term (the contact terms of :mod:`model.dcog.energies` through
:mod:`model.dcog.fused`, one autograd node with the same values and gradients). Nearest-neighbour
*indices and targets* come in from the caller (they are found without gradients, by
:mod:`model.dcog.proximity`), random numbers for Drop too, so both functions are plain
differentiable arithmetic.

Parameters per candidate, x: (B, 51) = hand_pose (45, absolute axis-angle) | r (3) | δ (3), in the
candidate's own frame: R = R0 exp(r), T = T0 + R0 δ, v = R (v_art − pivot) + T (metres, DCoG's
internal frame), which keeps the run rotation-equivariant.
"""

from __future__ import annotations

import torch
from torch import Tensor

from ..hand.layer import SubsetSkinning
from ..hand.limits import limit_penalty
from .energies import Energies
from .fused import contact_energies

POSE, ROT, SHIFT = slice(0, 45), slice(45, 48), slice(48, 51)
PARAMS = 51


def posed(
    x: Tensor, R0: Tensor, T0: Tensor, pivot: Tensor, skin: SubsetSkinning
) -> tuple[Tensor, Tensor, Tensor, Tensor]:
    """x: (B, 51); R0: (B, 3, 3); T0: (B, 3); pivot: (3,) -> (vertices (B, S, 3), unit normals
    (B, S, 3) of the skinned subset, R (B, 3, 3), T (B, 3)).

    The global rotation enters the kinematic chain as the root's rotation (about the rest root
    joint j0), and one translation per candidate moves the pivot: R (v − j0) + j0 + R (j0 − pivot)
    + T − j0 = R (v − pivot) + T.
    """
    v, n, R = skin(x[:, POSE], x[:, ROT], R0)
    T = T0 + (R0 @ x[:, SHIFT, None])[..., 0]
    j0 = skin.joints[0]
    offset = (R @ (j0 - pivot)[:, None])[..., 0] + T - j0
    return v + offset[:, None], n, R, T


def energies(
    v: Tensor,
    n: Tensor,
    pose: Tensor,
    tip_idx: Tensor,
    tip_mask: Tensor,
    finger_idx: Tensor,
    contacts: Tensor,
    contact_mask: Tensor,
    finger_weights: Tensor,
    dcf_targets: Tensor,
    pen_points: Tensor,
    pen_nearest: Tensor,
    pen_valid: Tensor,
    frames: Tensor,
    limits: Tensor,
    net: Tensor,
    scene: Tensor,
    drop_p: float,
    u: Tensor | None,
) -> Energies:
    """Every term for B candidates.

    v, n: (B, S, 3) posed vertices and unit normals; pose: (B, 45); tip_idx / tip_mask: (5, T);
    finger_idx: (M,) positions in S of E_dcf's vertices; contacts / contact_mask: (5, K, 3) /
    (5, K) the map's points per finger, padded; finger_weights: (5,); dcf_targets: (B, M, 3) the
    nearest object point of each of those vertices; pen_points / pen_nearest / pen_valid: (B, M', 3)
    object points near each hand, (B, M') their nearest vertex (positions in S), validity; frames
    (15, 3, 3) / limits (15, 3, 2): the joint-limit term's; net: (B,) E_net (or its linearisation,
    or zeros); scene: (B,) E_scene (or zeros); u: (B, 10 T + M) uniform samples for Drop (None: no Drop).
    """
    c = contact_energies(
        v,
        n,
        tip_idx,
        tip_mask,
        contacts,
        contact_mask,
        finger_weights,
        finger_idx,
        dcf_targets,
        pen_points,
        pen_nearest,
        pen_valid,
        drop_p,
        u,
    )
    limit = limit_penalty(pose, frames, limits)
    return Energies(c.dis, c.dct, c.dcf, net, c.pen, limit, scene, c.inside, c.tip_sq_dist)


def drop_samples(generator: torch.Generator, B: int, T: int, M: int, like: Tensor) -> Tensor:
    """(B, 10 T + M) uniform samples: two Drops over (5, T) tips and one over M finger vertices."""
    return torch.rand((B, 10 * T + M), generator=generator, dtype=like.dtype, device=like.device)
