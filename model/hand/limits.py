"""Anatomical joint frames and joint limits for MANO-format hands.

MANO's ``hand_pose`` holds one axis-angle vector per non-root joint, expressed in the rest-pose
frame of the model. To state clinical limits we express each vector in an anatomical frame of its
joint, computed from the rest joints of any MANO-format right hand:

* twist: along the bone (joint -> child joint; the distal joints reuse their middle segment);
* flexion: ``twist x palmar``, so a positive angle curls the finger towards the palm;
* abduction: the palmar direction itself (the palm normal, for the thumb turned towards the index);
  for the thumb its sign is flipped (:func:`angle_frames`) so positive means away from the index.

The components of ``A_j r_j`` (flexion, abduction, twist) are the angles limited below. For
combined rotations they approximate Euler angles; the limits are soft guides for optimization.

Ranges (degrees) follow commonly tabulated clinical ranges of motion (AAOS 1965; Hume et al., J
Hand Surg 15A:240-243, 1990): MCP flexion 0-90 with about 20 of hyperextension in the table as
-10 here, abduction about +-20; PIP 0-100; DIP 0-80; thumb CMC flexion/extension about 50-60 total
and abduction up to 45 with axial rotation during opposition; thumb MCP 0-60; thumb IP 0-80 with
about 15 of hyperextension. Non-flexion axes of hinge joints get +-5 to +-10 degrees of play.
"""

from __future__ import annotations

import numpy as np
import torch
from torch import Tensor

from .topology import FINGER_JOINTS

AXES = ("flexion", "abduction", "twist")

#: (15, 3, 2) lower/upper limits in degrees, rows in MANO joint order 1..15, columns AXES.
_FINGER = {1: ((-10, 90), (-20, 20), (-10, 10)), 2: ((0, 100), (-5, 5), (-5, 5)), 3: ((0, 80), (-5, 5), (-5, 5))}
_THUMB = {1: ((-20, 50), (-30, 45), (-30, 30)), 2: ((0, 60), (-10, 10), (-10, 10)), 3: ((-15, 80), (-5, 5), (-5, 5))}


def joint_limits_deg() -> np.ndarray:
    """(15, 3, 2) limits in degrees for joints 1..15 (MANO order), axes (flexion, abduction, twist)."""
    out = np.zeros((15, 3, 2))
    for finger, joints in FINGER_JOINTS.items():
        table = _THUMB if finger == "thumb" else _FINGER
        for k, j in enumerate(joints, start=1):
            out[j - 1] = np.asarray(table[k], dtype=np.float64)
    return out


def palmar_normal(joints: np.ndarray) -> np.ndarray:
    """Unit normal of the palm pointing out of the palmar side, from rest joints (16, 3) of a right hand."""
    n = np.cross(joints[1] - joints[0], joints[7] - joints[0])
    return n / np.linalg.norm(n)


def anatomical_frames(joints: np.ndarray) -> np.ndarray:
    """(15, 3, 3) frames for joints 1..15; row 0 flexion axis, row 1 abduction (palmar) axis, row 2
    twist (bone) axis, all unit and orthogonal, in the model's rest frame.

    joints: (16, 3) rest joints of a right hand in MANO order (any units).
    """
    n = palmar_normal(joints)
    frames = np.zeros((15, 3, 3))
    for finger, (j1, j2, j3) in FINGER_JOINTS.items():
        for j, child in ((j1, j2), (j2, j3), (j3, None)):
            t = joints[child] - joints[j] if child is not None else joints[j3] - joints[j2]
            t = t / np.linalg.norm(t)
            p = n
            if finger == "thumb":
                # The thumb pad faces partly towards the index finger.
                to_index = joints[1] - joints[j]
                p = n + to_index / np.linalg.norm(to_index)
            p = p - (p @ t) * t
            p = p / np.linalg.norm(p)
            f = np.cross(t, p)
            frames[j - 1] = np.stack([f, p, t])
    return frames


def angle_frames(joints: np.ndarray) -> np.ndarray:
    """(15, 3, 3) the frames in which joint angles and limits are stated: :func:`anatomical_frames`
    with the thumb's abduction axis negated, so that positive thumb abduction moves the thumb away
    from the index finger (radial/palmar abduction) as in clinical usage. Orthonormal, so the
    transpose inverts it."""
    frames = anatomical_frames(joints).copy()
    for j in FINGER_JOINTS["thumb"]:
        frames[j - 1, 1] *= -1
    return frames


def to_anatomical(hand_pose: Tensor, frames: Tensor) -> Tensor:
    """hand_pose: (B, 45) axis-angle (absolute, flat-hand convention) -> (B, 15, 3) radians along
    (flexion, abduction, twist)."""
    r = hand_pose.reshape(hand_pose.shape[0], 15, 3)
    return torch.einsum("jab,njb->nja", frames, r)


def from_anatomical(angles: Tensor, frames: Tensor) -> Tensor:
    """Inverse of :func:`to_anatomical`: (B, 15, 3) -> (B, 45)."""
    return torch.einsum("jab,nja->njb", frames, angles).reshape(angles.shape[0], 45)


def limit_penalty(hand_pose: Tensor, frames: Tensor, limits_rad: Tensor) -> Tensor:
    """Squared violation of the limits, summed per hand.

    hand_pose: (B, 45); frames: (15, 3, 3); limits_rad: (15, 3, 2) -> (B,) radians squared; zero
    inside the limits, differentiable everywhere.
    """
    a = to_anatomical(hand_pose, frames)
    lo, hi = limits_rad[..., 0], limits_rad[..., 1]
    return (torch.relu(lo - a) ** 2 + torch.relu(a - hi) ** 2).sum(dim=(1, 2))


def clamp_to_limits(hand_pose: Tensor, frames: Tensor, limits_rad: Tensor) -> Tensor:
    """Project each joint's anatomical angles into the limits; returns (B, 45)."""
    a = to_anatomical(hand_pose, frames)
    return from_anatomical(torch.maximum(torch.minimum(a, limits_rad[..., 1]), limits_rad[..., 0]), frames)
