"""Exact conversions between rigid motions of a posed hand and MANO's (global_orient, transl).

MANO poses a hand as ``v = R_g (v_art - j0) + j0 + transl`` where ``v_art`` is the articulated
hand before the global rotation and ``j0`` (B, 3) the shaped rest root joint
(:meth:`HandLayer.root_joint`). All tensors are batched: R (B, 3, 3), t (B, 3), metres.
"""

from torch import Tensor

from .rotations import axis_angle_to_matrix, matrix_to_axis_angle


def mano_to_rigid(global_orient: Tensor, transl: Tensor, root_joint: Tensor) -> tuple[Tensor, Tensor]:
    """(global_orient, transl) -> (R, t) with ``v = R v_art + t``."""
    R = axis_angle_to_matrix(global_orient)
    t = root_joint - (R @ root_joint[..., None])[..., 0] + transl
    return R, t


def rigid_to_mano(R: Tensor, t: Tensor, root_joint: Tensor) -> tuple[Tensor, Tensor]:
    """(R, t) with ``v = R v_art + t`` -> (global_orient, transl). Inverse of :func:`mano_to_rigid`."""
    go = matrix_to_axis_angle(R)
    transl = t - root_joint + (R @ root_joint[..., None])[..., 0]
    return go, transl


def apply_rigid(
    R: Tensor, t: Tensor, global_orient: Tensor, transl: Tensor, root_joint: Tensor
) -> tuple[Tensor, Tensor]:
    """Move a posed hand by ``x -> R x + t``; return the (global_orient, transl) of the moved hand."""
    Rg, tg = mano_to_rigid(global_orient, transl, root_joint)
    return rigid_to_mano(R @ Rg, (R @ tg[..., None])[..., 0] + t, root_joint)


__all__ = ["mano_to_rigid", "rigid_to_mano", "apply_rigid"]
