"""The six-direction hold test: the protocol's drop run with gravity along ±x, ±y and ±z in turn.

The paper's drop pulls along one direction (+y); an object that merely rests on a palm facing
the other way passes it. DexGraspNet-style evaluations ask a grasp to hold against gravity from
every axis direction instead. Each drop here is the protocol's own (same steps, solver iterations,
friction, V-HACD object, a fresh pybullet client); only the gravity vector changes, with the
protocol's magnitude. A direction holds when the object's centre moves less than the threshold.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from .config import SimulationParams
from .simulation import SimObject, drop_displacement

#: The six directions, in the object's frame, in the order results are reported.
HOLD_DIRECTIONS: tuple[str, ...] = ("+x", "-x", "+y", "-y", "+z", "-z")
_AXES = np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]], dtype=np.float64)


@dataclass(frozen=True)
class HoldResult:
    """displacements_cm: (6,) the object's centre travel under gravity along HOLD_DIRECTIONS, cm;
    holds: (6,) whether each moved less than threshold_cm; hold_directions: how many hold (0..6)."""

    displacements_cm: tuple[float, ...]
    holds: tuple[bool, ...]
    hold_directions: int
    threshold_cm: float

    @property
    def all_hold(self) -> bool:
        return self.hold_directions == len(HOLD_DIRECTIONS)


def hold_gravities(params: SimulationParams) -> np.ndarray:
    """(6, 3) gravity vectors, m/s²: the protocol's magnitude along each of HOLD_DIRECTIONS."""
    return _AXES * float(np.linalg.norm(params.gravity_m_s2))


def hold_test(
    hand_vertices: np.ndarray,
    hand_faces: np.ndarray,
    obj: SimObject,
    params: SimulationParams,
    threshold_cm: float,
    known: dict[tuple[float, float, float], float] | None = None,
) -> HoldResult:
    """Run the drop once per direction.

    hand_vertices: (V, 3) float metres, hand_faces: (F, 3) int, in the object's frame; obj: the
    prepared object (:func:`~model.evaluation.simulation.prepared_object`); threshold_cm: a
    direction holds when the displacement is below it (the protocol's 2 cm). known: displacements
    (cm) already measured under some gravity vector with these exact params, e.g. the protocol's own
    +y drop, which is then not run again.
    """
    known = known or {}
    out = []
    for g in hold_gravities(params):
        key = tuple(float(x) for x in g)
        if key in known:
            out.append(float(known[key]))
            continue
        out.append(drop_displacement(hand_vertices, hand_faces, obj, replace(params, gravity_m_s2=key)).displacement_cm)
    holds = tuple(bool(d < threshold_cm) for d in out)
    return HoldResult(tuple(out), holds, int(sum(holds)), float(threshold_cm))
