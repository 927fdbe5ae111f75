"""Left hands as mirror images of right ones, through the plane x = 0 of the model's frame.

MANO's left hand is its right hand mirrored in x (M = diag(−1, 1, 1)). Mirroring carries every
part of a MANO-format model and every pose over exactly:

- vertices, joints and shape directions: x negated; faces re-wound, so normals still point out;
- pose correctives: a joint rotation R becomes M R M, so the pose feature (R − I) entry (i, j)
  changes sign by m_i m_j, and the corrective's x component by −1 on top;
- axis-angle pose (global and per joint) ``(x, y, z) -> (x, −y, −z)``; the PCA mean and basis
  likewise; ``transl`` mirrored (x negated), since the rest root joint is mirrored too;
- joint limits: stated in anatomical frames built from the hand's own joints (:mod:`.limits`),
  so a hand mirrored with its pose obeys the mirrored limits.

A grasp of a left hand is therefore made as the right grasp of the mirrored object, mirrored back
(:meth:`model.pipeline.GraspPipeline.grasp`): the CVAE, trained on right hands, reads the mirrored
cloud and its map is the left hand's map point for point.
"""

from __future__ import annotations

import dataclasses
from typing import TYPE_CHECKING

import numpy as np

from ..errors import HandModelError

if TYPE_CHECKING:  # asset.py loads left hands through this module
    from .asset import HandAsset

SIDES = ("right", "left")
MIRROR = np.array([-1.0, 1.0, 1.0])
#: Axis-angle components under the mirror: (x, y, z) -> (x, -y, -z).
AXIS_ANGLE = np.array([1.0, -1.0, -1.0])


def other_side(side: str) -> str:
    if side not in SIDES:
        raise HandModelError(f"hand side must be one of {SIDES}, got {side!r}")
    return SIDES[1 - SIDES.index(side)]


def mirror_points(x: np.ndarray) -> np.ndarray:
    """(..., 3) -> (..., 3) with x negated."""
    return np.asarray(x) * MIRROR


def mirror_axis_angle(r: np.ndarray) -> np.ndarray:
    """(..., 3k) axis-angle vectors (any count, flat) -> the mirrored rotations, same shape."""
    a = np.asarray(r, dtype=np.float64)
    return (a.reshape(*a.shape[:-1], -1, 3) * AXIS_ANGLE).reshape(a.shape)


def mirror_asset(asset: HandAsset) -> HandAsset:
    """The hand of the other side: every array mirrored (module docstring), tip vertices the same."""
    m = MIRROR
    # Pose feature k = 9 (j - 1) + 3 a + b holds (R_j - I)[a, b]; under M R M it picks up m_a m_b.
    sign_ab = np.outer(m, m).reshape(9)
    feature_sign = np.tile(sign_ab, asset.posedirs.shape[2] // 9)
    return dataclasses.replace(
        asset,
        v_template=asset.v_template * m,
        faces=asset.faces[:, ::-1].copy(),
        shapedirs=asset.shapedirs * m[None, :, None],
        posedirs=asset.posedirs * m[None, :, None] * feature_sign[None, None, :],
        hands_components=asset.hands_components * np.tile(AXIS_ANGLE, 15)[None, :],
        hands_mean=asset.hands_mean * np.tile(AXIS_ANGLE, 15),
        side=other_side(asset.side),
        source=f"{asset.source} (mirrored)" if asset.source else "mirrored",
        meta=dict(asset.meta),
    )


def left_shapedirs_fixed(asset: HandAsset) -> tuple[HandAsset, bool]:
    """A left MANO file whose shape directions are still the right hand's in x (the official
    MANO_LEFT.pkl is known to ship so; smplx issue 48) -> (the asset with their x negated, True);
    any other asset -> (it, False). Told by MANO's first shape direction, which grows the hand
    about its centre: its x part must correlate with x the way its y and z parts do with y and z."""
    if asset.side != "left" or asset.shapedirs.shape[2] == 0:
        return asset, False
    v = asset.v_template - asset.v_template.mean(0)
    d = asset.shapedirs[:, :, 0]
    corr = [np.corrcoef(d[:, k], v[:, k])[0, 1] if d[:, k].std() > 0 else 0.0 for k in range(3)]
    if corr[0] < -0.3 and corr[1] > 0.3 and corr[2] > 0.3:
        sd = asset.shapedirs.copy()
        sd[:, 0, :] *= -1
        return dataclasses.replace(asset, shapedirs=sd), True
    return asset, False
