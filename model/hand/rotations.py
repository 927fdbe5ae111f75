"""Rotation conversions, batched and differentiable.

All functions accept any leading batch shape ``(...)``; angles are radians.
"""

import torch
from torch import Tensor


def skew(v: Tensor) -> Tensor:
    """Cross-product matrices.

    v: (..., 3) -> (..., 3, 3) with ``skew(v) @ u == cross(v, u)``.
    """
    x, y, z = v.unbind(-1)
    o = torch.zeros_like(x)
    return torch.stack([o, -z, y, z, o, -x, -y, x, o], dim=-1).reshape(v.shape[:-1] + (3, 3))


def axis_angle_to_matrix(rotvec: Tensor) -> Tensor:
    """Rodrigues' formula.

    rotvec: (..., 3) axis-angle (axis times angle, radians) -> (..., 3, 3) rotation matrices.

    Uses Taylor series below 1e-4 rad, so the value and the gradient are exact and finite at zero
    (DCoG starts many joints at exactly zero).
    """
    theta2 = (rotvec * rotvec).sum(-1, keepdim=True)
    small = theta2 < 1e-8
    safe2 = torch.where(small, torch.ones_like(theta2), theta2)
    theta = safe2.sqrt()
    # R = I + a K + b K^2 with K = skew(rotvec) (not unit-normalised).
    a = torch.where(small, 1.0 - theta2 / 6.0, torch.sin(theta) / theta)
    b = torch.where(small, 0.5 - theta2 / 24.0, (1.0 - torch.cos(theta)) / safe2)
    K = skew(rotvec)
    eye = torch.eye(3, dtype=rotvec.dtype, device=rotvec.device).expand_as(K)
    return eye + a[..., None] * K + b[..., None] * (K @ K)


def matrix_to_quaternion(R: Tensor) -> Tensor:
    """Rotation matrices (..., 3, 3) -> unit quaternions (..., 4) as (w, x, y, z), w >= 0.

    Shepperd's method: the largest of the four candidate denominators is used, so the result is
    accurate for every rotation, 180 degrees included.
    """
    m = R
    m00, m11, m22 = m[..., 0, 0], m[..., 1, 1], m[..., 2, 2]
    tr = m00 + m11 + m22
    cand = torch.stack([tr, m00, m11, m22], dim=-1)
    choice = cand.argmax(-1)
    q_w = torch.stack(
        [1 + tr, m[..., 2, 1] - m[..., 1, 2], m[..., 0, 2] - m[..., 2, 0], m[..., 1, 0] - m[..., 0, 1]], -1
    )
    q_x = torch.stack(
        [m[..., 2, 1] - m[..., 1, 2], 1 + m00 - m11 - m22, m[..., 0, 1] + m[..., 1, 0], m[..., 0, 2] + m[..., 2, 0]],
        -1,
    )
    q_y = torch.stack(
        [m[..., 0, 2] - m[..., 2, 0], m[..., 0, 1] + m[..., 1, 0], 1 - m00 + m11 - m22, m[..., 1, 2] + m[..., 2, 1]],
        -1,
    )
    q_z = torch.stack(
        [m[..., 1, 0] - m[..., 0, 1], m[..., 0, 2] + m[..., 2, 0], m[..., 1, 2] + m[..., 2, 1], 1 - m00 - m11 + m22],
        -1,
    )
    allq = torch.stack([q_w, q_x, q_y, q_z], dim=-2)  # (..., 4 candidates, 4 components)
    idx = choice[..., None, None].expand(choice.shape + (1, 4))
    q = allq.gather(-2, idx).squeeze(-2)
    q = q / q.norm(dim=-1, keepdim=True)
    return torch.where(q[..., :1] < 0, -q, q)


def quaternion_to_axis_angle(q: Tensor) -> Tensor:
    """Unit quaternions (..., 4) as (w, x, y, z) -> axis-angle (..., 3) with angle in [0, pi]."""
    q = torch.where(q[..., :1] < 0, -q, q)
    v = q[..., 1:]
    s = v.norm(dim=-1, keepdim=True)
    angle = 2.0 * torch.atan2(s, q[..., :1])
    small = s < 1e-7
    # angle / s -> 2 / w as s -> 0.
    scale = torch.where(small, 2.0 / q[..., :1].clamp_min(1e-12), angle / torch.where(small, torch.ones_like(s), s))
    return v * scale


def matrix_to_axis_angle(R: Tensor) -> Tensor:
    """Rotation matrices (..., 3, 3) -> axis-angle (..., 3), angle in [0, pi]."""
    return quaternion_to_axis_angle(matrix_to_quaternion(R))
