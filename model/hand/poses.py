"""Named articulations of any MANO-format right hand, built from anatomical angles.

Every pose is an absolute 45-d axis-angle ``hand_pose`` (flat-hand convention), computed from
per-joint (flexion, abduction, twist) angles in degrees through the joint frames of
:mod:`model.hand.limits`, so the same call gives the same gesture on the official MANO and on the
built-in hand.
"""

from __future__ import annotations

import numpy as np

from .asset import HandAsset
from .limits import angle_frames
from .topology import FINGER_JOINTS


def pose_from_anatomical(asset: HandAsset, angles_deg: dict[int, tuple[float, float, float]]) -> np.ndarray:
    """angles_deg: {joint (1..15): (flexion, abduction, twist)} -> (45,) axis-angle, radians."""
    frames = angle_frames(asset.rest_joints())
    out = np.zeros((15, 3))
    for j, ang in angles_deg.items():
        out[j - 1] = frames[j - 1].T @ np.deg2rad(np.asarray(ang, dtype=np.float64))
    return out.reshape(45)


def finger_flexion_pose(
    asset: HandAsset, mcp: float, pip: float, dip: float, thumb: tuple[float, float, float, float] = (0, 0, 0, 0)
) -> np.ndarray:
    """The four fingers flexed by (mcp, pip, dip) degrees; thumb as (CMC flexion, CMC abduction,
    MCP flexion, IP flexion) degrees."""
    angles: dict[int, tuple[float, float, float]] = {}
    for f, (j1, j2, j3) in FINGER_JOINTS.items():
        if f == "thumb":
            angles[j1] = (thumb[0], thumb[1], 0.0)
            angles[j2] = (thumb[2], 0.0, 0.0)
            angles[j3] = (thumb[3], 0.0, 0.0)
        else:
            angles[j1] = (mcp, 0.0, 0.0)
            angles[j2] = (pip, 0.0, 0.0)
            angles[j3] = (dip, 0.0, 0.0)
    return pose_from_anatomical(asset, angles)


def fist_pose(asset: HandAsset) -> np.ndarray:
    """A closed fist: MCP 80, PIP 95, DIP 60 degrees; the thumb flexed alongside the index."""
    return finger_flexion_pose(asset, 80.0, 95.0, 60.0, thumb=(0.0, -10.0, 15.0, 20.0))


def pregrasp_pose(asset: HandAsset) -> np.ndarray:
    """The slightly flexed open hand DCoG starts from (GrainGrasp Fig. 3c): MCP 10, PIP 15, DIP 10,
    the thumb abducted away from the index and slightly flexed, ready to oppose the fingers."""
    return finger_flexion_pose(asset, 10.0, 15.0, 10.0, thumb=(15.0, 20.0, 10.0, 10.0))
