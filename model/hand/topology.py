"""The hand's skeleton as MANO defines it: joint names and parents, the fingers in the order of the
contact-map classes, each finger's joints, and the fingertip vertices. Every hand model, built-in
or a user's MANO file, shares this skeleton; the mesh itself lives in :mod:`model.hand.asset`.
"""

from __future__ import annotations

import numpy as np

from ..errors import HandModelError

#: MANO's joint order (16 joints) and parents.
JOINT_NAMES = (
    "wrist",
    "index1",
    "index2",
    "index3",
    "middle1",
    "middle2",
    "middle3",
    "pinky1",
    "pinky2",
    "pinky3",
    "ring1",
    "ring2",
    "ring3",
    "thumb1",
    "thumb2",
    "thumb3",
)
MANO_PARENTS = (-1, 0, 1, 2, 0, 4, 5, 0, 7, 8, 0, 10, 11, 0, 13, 14)
#: Fingers in the order of the contact-map classes 1..5 (0 is "no contact").
FINGERS = ("thumb", "index", "middle", "ring", "pinky")
#: The three joints of each finger, proximal to distal, as indices into JOINT_NAMES.
FINGER_JOINTS = {
    "thumb": (13, 14, 15),
    "index": (1, 2, 3),
    "middle": (4, 5, 6),
    "ring": (10, 11, 12),
    "pinky": (7, 8, 9),
}
#: Fingertip vertices of the official MANO topology (778 vertices), as used by smplx and manopth.
MANO_TIP_VERTEX_IDS = (744, 320, 443, 554, 671)


def fingertip_vertex_ids(vertices: np.ndarray, weights: np.ndarray, joints: np.ndarray) -> np.ndarray:
    """(5,) per finger the vertex furthest along its distal bone, among the vertices its distal joint
    dominates. vertices: (V, 3); weights: (V, 16); joints: (16, 3) rest joints."""
    ids = []
    for f in FINGERS:
        j2, j3 = FINGER_JOINTS[f][1:]
        d = joints[j3] - joints[j2]
        d = d / np.linalg.norm(d)
        score = np.where(weights.argmax(1) == j3, (vertices - joints[j3]) @ d, -np.inf)
        if not np.isfinite(score).any():
            raise HandModelError(f"no vertex is dominated by the distal {f} joint; cannot find its tip")
        ids.append(int(np.argmax(score)))
    return np.asarray(ids, dtype=np.int64)
