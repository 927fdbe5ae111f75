"""Hand regions: per finger, the fingertip pad and the palmar side of the whole finger.

GrainGrasp uses two hand-painted vertex sets per finger: T (fingertip pads, whose nearest object
points make the contact map, and which E_dis / E_dct pull onto it) and F (the palmar side of the
finger, whose normals E_dcf aligns with the object). Here both are computed from any MANO-format
model's skinning weights and rest geometry, and can be overridden by JSON files in GrainGrasp's
format ``{"thumb": [ids], "index": [...], "middle": [...], "ring": [...], "pinky": [...]}``.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import HandModelError
from ..geometry.mesh import vertex_normals
from .asset import HandAsset
from .limits import anatomical_frames
from .topology import FINGER_JOINTS, FINGERS

#: A vertex is palmar when its normal is within this angle of the segment's palmar direction.
TIP_MAX_ANGLE_DEG = 60.0
FINGER_MAX_ANGLE_DEG = 65.0
#: The pad is the part of the distal segment beyond this fraction of its length (DIP -> tip).
TIP_START_FRACTION = 0.25


@dataclass(frozen=True)
class HandRegions:
    """Vertex ids per finger (FINGERS order): ``tips`` (fingertip pads) and ``fingers`` (palmar
    side of the whole finger). ``source`` says "auto" or the JSON path per kind."""

    tips: dict[str, np.ndarray]
    fingers: dict[str, np.ndarray]
    source: dict[str, str]

    def counts(self) -> dict[str, dict[str, int]]:
        return {f: {"tip": int(len(self.tips[f])), "finger": int(len(self.fingers[f]))} for f in FINGERS}

    def tip_labels(self, num_vertices: int) -> np.ndarray:
        """(V,) int64: 1..5 for the tip region of thumb..pinky, 0 elsewhere."""
        lab = np.zeros(num_vertices, dtype=np.int64)
        for c, f in enumerate(FINGERS, start=1):
            lab[self.tips[f]] = c
        return lab


def auto_regions(asset: HandAsset) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]]:
    """Fingertip pads and palmar finger regions from skinning weights and rest geometry."""
    v = asset.v_template
    J = asset.rest_joints()
    normals = vertex_normals(v, asset.faces)
    frames = anatomical_frames(J)
    dominant = asset.weights.argmax(1)
    cos_tip = np.cos(np.deg2rad(TIP_MAX_ANGLE_DEG))
    cos_finger = np.cos(np.deg2rad(FINGER_MAX_ANGLE_DEG))
    tips, fingers = {}, {}
    for f in FINGERS:
        j1, j2, j3 = FINGER_JOINTS[f]
        tip_v = v[asset.tip_vertex_ids[FINGERS.index(f)]]
        axis = tip_v - J[j3]
        length = np.linalg.norm(axis)
        frac = ((v - J[j3]) @ axis) / length**2
        palmar3 = frames[j3 - 1][1]
        tip = (dominant == j3) & (normals @ palmar3 > cos_tip) & (frac > TIP_START_FRACTION)
        seg_palmar = np.zeros_like(v)
        for j in (j1, j2, j3):
            seg_palmar[dominant == j] = frames[j - 1][1]
        # The thumb's metacarpal segment is the thenar eminence, part of the palm, not the finger.
        on_finger = np.isin(dominant, (j2, j3) if f == "thumb" else (j1, j2, j3))
        finger = on_finger & ((normals * seg_palmar).sum(1) > cos_finger)
        tips[f] = np.flatnonzero(tip)
        fingers[f] = np.flatnonzero(finger)
        if len(tips[f]) == 0 or len(fingers[f]) == 0:
            raise HandModelError(f"automatic regions found no {f} vertices; supply region JSON files")
    return tips, fingers


def load_region_json(path: str | os.PathLike[str], num_vertices: int) -> dict[str, np.ndarray]:
    """Read ``{"thumb": [ids], ..., "pinky": [ids]}``; ids must be valid vertex indices."""
    p = Path(path)
    try:
        data = json.loads(p.read_text())
    except FileNotFoundError:
        raise HandModelError(f"region file not found: {p}") from None
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise HandModelError(f"{p.name}: not valid JSON ({exc})") from None
    if not isinstance(data, dict) or set(data) != set(FINGERS):
        raise HandModelError(f"{p.name}: expected an object with exactly the keys {', '.join(FINGERS)}")
    out = {}
    for f in FINGERS:
        ids = data[f]
        if not isinstance(ids, list) or not ids or not all(isinstance(i, int) and not isinstance(i, bool) for i in ids):
            raise HandModelError(f"{p.name}: '{f}' must be a non-empty list of integer vertex ids")
        arr = np.unique(np.asarray(ids, dtype=np.int64))
        if arr.min() < 0 or arr.max() >= num_vertices:
            raise HandModelError(f"{p.name}: '{f}' has ids outside 0..{num_vertices - 1}")
        out[f] = arr
    return out


def hand_regions(
    asset: HandAsset,
    tip_json: str | os.PathLike[str] | None = None,
    finger_json: str | os.PathLike[str] | None = None,
) -> HandRegions:
    """Regions of ``asset``: automatic, with either kind replaced by a JSON file when given."""
    tips, fingers = auto_regions(asset)
    source = {"tips": "auto", "fingers": "auto"}
    if tip_json is not None:
        tips = load_region_json(tip_json, asset.num_vertices)
        source["tips"] = str(tip_json)
    if finger_json is not None:
        fingers = load_region_json(finger_json, asset.num_vertices)
        source["fingers"] = str(finger_json)
    return HandRegions(tips=tips, fingers=fingers, source=source)
