"""Every parameter of the evaluation protocol in one frozen dataclass, passed in explicitly.

The defaults are the protocol the GrainGrasp paper reports, which follows GraspTTA's evaluation:
0.5 cm surface voxels, a 35-step pybullet drop under +y gravity with a V-HACD object, and the
paper's success thresholds (5 cm³, 2 cm; GraspTTA's own filtering uses 4 cm³ and 3 cm). State
:meth:`EvaluationConfig.protocol` beside every figure: the V-HACD resolution alone shifts the
displacement distribution.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from ..errors import InputError


def default_vhacd_cache_dir() -> Path:
    """~/.cache/graingrasp/vhacd: decompositions are slow to make and reused across runs."""
    return Path.home() / ".cache" / "graingrasp" / "vhacd"


@dataclass(frozen=True)
class VhacdParams:
    """pybullet's built-in V-HACD, at GraspTTA's parameters.

    The names follow ``pybullet.vhacd``'s keywords (see :meth:`as_pybullet_kwargs`). gamma, depth,
    pca, mode and convexhull_approximation are pybullet's own defaults, spelled out so that a change
    of default in a later pybullet cannot silently change the protocol.
    """

    resolution: int = 1000
    concavity: float = 0.001
    alpha: float = 0.05
    beta: float = 0.0
    gamma: float = 0.0005
    plane_downsampling: int = 4
    convexhull_downsampling: int = 4
    max_vertices_per_hull: int = 64
    min_volume_per_hull: float = 1e-4
    depth: int = 20
    pca: int = 0
    mode: int = 0
    convexhull_approximation: int = 1

    def __post_init__(self) -> None:
        if self.resolution < 1:
            raise InputError(f"vhacd.resolution must be >= 1, got {self.resolution}", field="vhacd.resolution")
        if not 4 <= self.max_vertices_per_hull <= 1024:
            raise InputError(
                f"vhacd.max_vertices_per_hull must be in 4..1024, got {self.max_vertices_per_hull}",
                field="vhacd.max_vertices_per_hull",
            )

    def as_pybullet_kwargs(self) -> dict[str, float | int]:
        return {
            "resolution": int(self.resolution),
            "concavity": float(self.concavity),
            "alpha": float(self.alpha),
            "beta": float(self.beta),
            "gamma": float(self.gamma),
            "planeDownsampling": int(self.plane_downsampling),
            "convexhullDownsampling": int(self.convexhull_downsampling),
            "maxNumVerticesPerCH": int(self.max_vertices_per_hull),
            "minVolumePerCH": float(self.min_volume_per_hull),
            "depth": int(self.depth),
            "pca": int(self.pca),
            "mode": int(self.mode),
            "convexhullApproximation": int(self.convexhull_approximation),
        }


@dataclass(frozen=True)
class SimulationParams:
    """The drop test: a static hand, a dynamic object, gravity along +y.

    time_step_s and steps: 35 steps of 1/240 s (0.146 s); gravity_m_s2: (3,) world gravity, m/s²;
    solver_iterations: pybullet's numSolverIterations; lateral_friction: both bodies;
    hand_restitution / object_restitution: pybullet restitution; object_mass_kg: the object's mass
    (the hand is static, mass 0).
    """

    time_step_s: float = 1.0 / 240.0
    steps: int = 35
    gravity_m_s2: tuple[float, float, float] = (0.0, 9.8, 0.0)
    solver_iterations: int = 150
    lateral_friction: float = 3.0
    hand_restitution: float = 0.0
    object_restitution: float = 0.5
    object_mass_kg: float = 1.0

    def __post_init__(self) -> None:
        if not (self.time_step_s > 0 and math.isfinite(self.time_step_s)):
            raise InputError(
                f"simulation.time_step_s must be positive, got {self.time_step_s}", field="simulation.time_step_s"
            )
        if self.steps < 1:
            raise InputError(f"simulation.steps must be >= 1, got {self.steps}", field="simulation.steps")
        if len(self.gravity_m_s2) != 3 or not all(math.isfinite(g) for g in self.gravity_m_s2):
            raise InputError(
                f"simulation.gravity_m_s2 must be 3 finite numbers, got {self.gravity_m_s2}",
                field="simulation.gravity_m_s2",
            )
        if not self.object_mass_kg > 0:
            raise InputError(
                f"simulation.object_mass_kg must be positive, got {self.object_mass_kg}",
                field="simulation.object_mass_kg",
            )


@dataclass(frozen=True)
class EvaluationConfig:
    """Options of :func:`model.evaluation.evaluate_grasp`.

    voxel_pitch_m: the object's surface-voxel pitch (0.005 m = 0.5 cm); inside_threshold: a point is
    inside a mesh when its winding number exceeds this; success_volume_cm3 / success_displacement_cm:
    a grasp succeeds when both figures are strictly below these; closure_friction: μ of the
    force-closure ε (GraspIt's Ferrari–Canny, reported beside the protocol); hold_test: also run the
    drop with gravity along each of ±x, ±y, ±z (5 more drops: +y is the protocol's own); hold_failures: run those
    drops on grasps that fail the protocol too (False: such a grasp's strict success is False without them, as
    it must be, and its hold figures are None; the data engine saves simulation so);
    cache_dir: where V-HACD decompositions are kept (None: decompose every time, keep nothing).
    """

    voxel_pitch_m: float = 0.005
    inside_threshold: float = 0.5
    success_volume_cm3: float = 5.0
    success_displacement_cm: float = 2.0
    closure_friction: float = 0.5
    hold_test: bool = False
    hold_failures: bool = True
    simulation: SimulationParams = field(default_factory=SimulationParams)
    vhacd: VhacdParams = field(default_factory=VhacdParams)
    cache_dir: Path | None = field(default_factory=default_vhacd_cache_dir)

    def __post_init__(self) -> None:
        if not (self.voxel_pitch_m > 0 and math.isfinite(self.voxel_pitch_m)):
            raise InputError(f"voxel_pitch_m must be positive, got {self.voxel_pitch_m}", field="voxel_pitch_m")
        if not 0 < self.inside_threshold < 1:
            raise InputError(
                f"inside_threshold must be in (0, 1), got {self.inside_threshold}", field="inside_threshold"
            )
        if not (self.closure_friction >= 0 and math.isfinite(self.closure_friction)):
            raise InputError(
                f"closure_friction must be finite and >= 0, got {self.closure_friction}", field="closure_friction"
            )
        if self.cache_dir is not None and not isinstance(self.cache_dir, Path):
            object.__setattr__(self, "cache_dir", Path(self.cache_dir))

    def protocol(self) -> dict[str, Any]:
        """The parameters that change the numbers, for reports (the cache location is left out)."""
        return {
            "voxel_pitch_m": self.voxel_pitch_m,
            "inside_threshold": self.inside_threshold,
            "success_volume_cm3": self.success_volume_cm3,
            "success_displacement_cm": self.success_displacement_cm,
            "closure_friction": self.closure_friction,
            "hold_test": self.hold_test,
            "hold_failures": self.hold_failures,
            "simulation": asdict(self.simulation),
            "vhacd": asdict(self.vhacd),
        }
