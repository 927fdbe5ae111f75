"""GraspTTA's simulation displacement: hold the object in the static hand and let gravity act.

The hand is a static (mass 0) concave triangle mesh; the object is a dynamic body whose collision
shape is its V-HACD decomposition and whose centre of mass is the mean of its vertices (the body's
frame sits there). Gravity points along +y. The displacement is how far that centre moves in 35
steps of 1/240 s: an object nothing holds falls about 10.7 cm, one held firmly moves millimetres.

Each call opens its own pybullet DIRECT client and closes it in ``finally``; nothing global is
touched, so processes (and sequential calls in one process) never share simulation state.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .config import SimulationParams, VhacdParams
from .vhacd import Decomposition, convex_decomposition


@dataclass(frozen=True)
class SimObject:
    """An object ready to simulate: centre_m (3,) the vertex mean, metres, world frame; decomposition:
    its convex hulls, centred on that point."""

    centre_m: np.ndarray
    decomposition: Decomposition


@dataclass(frozen=True)
class DropResult:
    """displacement_cm: distance the object's centre travelled, cm; start_m / end_m: (3,) that
    centre before and after, metres."""

    displacement_cm: float
    start_m: np.ndarray
    end_m: np.ndarray


def _pybullet():
    import sys

    if "pybullet" in sys.modules:
        return sys.modules["pybullet"]
    # pybullet's C module prints its build time to file descriptor 1 on import, which would corrupt
    # JSON written to stdout: send that descriptor to /dev/null while importing.
    sys.stdout.flush()
    saved = os.dup(1)
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, 1)
        import pybullet
    except ImportError:
        raise ModuleNotFoundError("the simulation metric needs pybullet: pip install pybullet") from None
    finally:
        os.dup2(saved, 1)
        os.close(saved)
        os.close(devnull)
    return pybullet


@contextmanager
def prepared_object(
    obj_vertices: np.ndarray, obj_faces: np.ndarray, vhacd: VhacdParams, cache_dir: Path | None
) -> Iterator[SimObject]:
    """Centre the (cleaned) object on its vertex mean and decompose it (cached in cache_dir).

    obj_vertices: (V, 3) float64 metres; obj_faces: (F, 3) int64. With cache_dir None the hulls live
    in a temporary directory removed when the block ends.
    """
    v = np.asarray(obj_vertices, dtype=np.float64)
    centre = v.mean(0)
    if cache_dir is not None:
        yield SimObject(centre, convex_decomposition(v - centre, obj_faces, vhacd, Path(cache_dir)))
        return
    with tempfile.TemporaryDirectory(prefix="graingrasp-vhacd-") as tmp:
        yield SimObject(centre, convex_decomposition(v - centre, obj_faces, vhacd, Path(tmp)))


def drop_displacement(
    hand_vertices: np.ndarray | None, hand_faces: np.ndarray | None, obj: SimObject, params: SimulationParams
) -> DropResult:
    """Run the drop test once in a fresh DIRECT client.

    hand_vertices: (V, 3) float metres, hand_faces: (F, 3) int, the hand as posed (open wrist and
    all: it is a surface for contacts, not a solid); None for no hand (a free fall, for checks).
    """
    p = _pybullet()
    cid = p.connect(p.DIRECT)
    if cid < 0:
        raise RuntimeError("pybullet could not open a DIRECT client")
    try:
        p.setPhysicsEngineParameter(
            fixedTimeStep=params.time_step_s, numSolverIterations=params.solver_iterations, physicsClientId=cid
        )
        p.setTimeStep(params.time_step_s, physicsClientId=cid)
        p.setGravity(*params.gravity_m_s2, physicsClientId=cid)
        if hand_vertices is not None and hand_faces is not None:
            hand_shape = p.createCollisionShape(
                p.GEOM_MESH,
                vertices=np.asarray(hand_vertices, dtype=np.float64).tolist(),
                indices=np.asarray(hand_faces, dtype=np.int64).reshape(-1).tolist(),
                flags=p.GEOM_FORCE_CONCAVE_TRIMESH,
                physicsClientId=cid,
            )
            hand = p.createMultiBody(baseMass=0, baseCollisionShapeIndex=hand_shape, physicsClientId=cid)
            p.changeDynamics(
                hand,
                -1,
                lateralFriction=params.lateral_friction,
                restitution=params.hand_restitution,
                physicsClientId=cid,
            )
        obj_shape = p.createCollisionShape(p.GEOM_MESH, fileName=str(obj.decomposition.path), physicsClientId=cid)
        start = np.asarray(obj.centre_m, dtype=np.float64)
        body = p.createMultiBody(
            baseMass=params.object_mass_kg,
            baseCollisionShapeIndex=obj_shape,
            basePosition=start.tolist(),
            physicsClientId=cid,
        )
        p.changeDynamics(
            body,
            -1,
            lateralFriction=params.lateral_friction,
            restitution=params.object_restitution,
            physicsClientId=cid,
        )
        for _ in range(params.steps):
            p.stepSimulation(physicsClientId=cid)
        end = np.asarray(p.getBasePositionAndOrientation(body, physicsClientId=cid)[0], dtype=np.float64)
    finally:
        p.disconnect(physicsClientId=cid)
    return DropResult(float(np.linalg.norm(end - start)) * 100.0, start, end)


def simulation_displacement(
    hand_vertices: np.ndarray | None,
    hand_faces: np.ndarray | None,
    obj_vertices: np.ndarray,
    obj_faces: np.ndarray,
    params: SimulationParams,
    vhacd: VhacdParams,
    cache_dir: Path | None,
) -> tuple[DropResult, Decomposition]:
    """Decompose the (cleaned) object, cached, and run :func:`drop_displacement` once.

    Shapes and units as in :func:`prepared_object` and :func:`drop_displacement`.
    """
    with prepared_object(obj_vertices, obj_faces, vhacd, cache_dir) as obj:
        return drop_displacement(hand_vertices, hand_faces, obj, params), obj.decomposition
