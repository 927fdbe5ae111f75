"""Anthropometric measurements of a MANO-format hand, in centimetres, for reports and tests."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..geometry.closure import close_boundaries
from .asset import HandAsset
from .limits import palmar_normal
from .topology import FINGERS


@dataclass(frozen=True)
class HandMeasurements:
    """length_cm: wrist joint to the middle fingertip along the hand's axis; breadth_cm: palm width
    across the metacarpal heads; volume_cm3: enclosed volume (open boundaries capped); watertight:
    whether the mesh itself is closed and 2-manifold."""

    length_cm: float
    breadth_cm: float
    volume_cm3: float
    watertight: bool


def measure_hand(asset: HandAsset) -> HandMeasurements:
    import trimesh

    v, J = asset.v_template, asset.rest_joints()
    axis = J[4] - J[0]
    axis /= np.linalg.norm(axis)
    tip = v[asset.tip_vertex_ids[FINGERS.index("middle")]]
    length = float((tip - J[0]) @ axis)
    lateral = np.cross(palmar_normal(J), axis)
    along = (v - J[0]) @ axis
    mcp_level = float((J[4] - J[0]) @ axis)
    palm = (asset.weights.argmax(1) == 0) & (along > 0.75 * mcp_level) & (along < 1.05 * mcp_level)
    side = (v[palm] - J[0]) @ lateral
    breadth = float(np.ptp(side)) if palm.any() else float("nan")
    mesh = trimesh.Trimesh(v, asset.faces, process=False)
    watertight = bool(mesh.is_watertight and mesh.is_winding_consistent)
    cv, cf = close_boundaries(v, asset.faces)
    volume = float(abs(trimesh.Trimesh(cv, cf, process=False).volume))
    return HandMeasurements(length * 100, breadth * 100, volume * 1e6, watertight)
