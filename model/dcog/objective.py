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

from typing import NamedTuple

import torch
from torch import Tensor

from ..hand.layer import SubsetSkinning
from ..hand.limits import limit_penalty
from .energies import Energies
from .fused import contact_energies
from .problem import DCoGProblem, HandView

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


class StepInputs(NamedTuple):
    """What one step's energies read besides the posed hands, all found without gradients.

    dcf_targets: (B, M, 3) the nearest object point of each of E_dcf's vertices; pen_points /
    pen_nearest / pen_valid: (B, M', 3) object points near each hand, (B, M') their nearest vertex
    (positions in S), validity; net: (B,) E_net (or its linearisation, or zeros); scene: (B,)
    E_scene (or zeros); drop_p: Drop's probability; u: (B, 10 T + M) uniform samples for Drop
    (None: no Drop)."""

    dcf_targets: Tensor
    pen_points: Tensor
    pen_nearest: Tensor
    pen_valid: Tensor
    net: Tensor
    scene: Tensor
    drop_p: float
    u: Tensor | None


def energies(v: Tensor, n: Tensor, pose: Tensor, problem: DCoGProblem, view: HandView, step: StepInputs) -> Energies:
    """Every term for B candidates.

    v, n: (B, S, 3) posed vertices and unit normals (metres); pose: (B, 45); problem: the run's
    fixed parts (the map's points per finger, the finger weights, the joint-limit frames and
    ranges); view: the hand's regions as this stage reads it; step: this step's targets.
    """
    c = contact_energies(
        v,
        n,
        view.tip_idx,
        view.tip_mask,
        problem.obj.contacts,
        problem.obj.contact_mask,
        problem.finger_weights,
        view.finger_idx,
        step.dcf_targets,
        step.pen_points,
        step.pen_nearest,
        step.pen_valid,
        step.drop_p,
        step.u,
    )
    limit = limit_penalty(pose, problem.frames, problem.limits)
    return Energies(c.dis, c.dct, c.dcf, step.net, c.pen, limit, step.scene, c.inside, c.tip_sq_dist)


def drop_samples(generator: torch.Generator, B: int, T: int, M: int, like: Tensor) -> Tensor:
    """(B, 10 T + M) uniform samples: two Drops over (5, T) tips and one over M finger vertices."""
    return torch.rand((B, 10 * T + M), generator=generator, dtype=like.dtype, device=like.device)
