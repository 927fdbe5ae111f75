"""The paper's evaluation metrics (GraspTTA's protocol with GrainGrasp's success thresholds).

:func:`evaluate_grasp` gives one grasp's penetration volume, maximum penetration depth,
simulation displacement and success; :func:`summarize` aggregates them; :func:`displacement_spread`
shows how chaotic one displacement is. Every protocol parameter is in :class:`EvaluationConfig`.
:mod:`.naturalness` measures what the protocol does not see (self-penetration, joint limits, finger
states, flat hands, thumb opposition; :func:`naturalness_from_mano` in one call), its thresholds in
:class:`NaturalnessConfig`. Its function ``naturalness.naturalness`` is not re-exported here: the name
would hide the module (``import model.evaluation.naturalness as m`` would give the function).
"""

from .config import EvaluationConfig, SimulationParams, VhacdParams, default_vhacd_cache_dir
from .meshes import CleanedMesh, CleaningReport, ClosedHand, clean_object_mesh, prepare_hand_mesh
from .metrics import GraspMetrics, evaluate_grasp
from .naturalness import (
    FingerState,
    Naturalness,
    NaturalnessConfig,
    naturalness_from_mano,
    summarize_naturalness,
)
from .penetration import PenetrationDepth, PenetrationVolume, penetration_depth, penetration_volume
from .spread import DisplacementSpread, displacement_spread
from .summary import MetricMeans, MetricsSummary, summarize
from .vhacd import ConvexDecompositionError

__all__ = [
    "CleanedMesh",
    "CleaningReport",
    "ClosedHand",
    "ConvexDecompositionError",
    "DisplacementSpread",
    "EvaluationConfig",
    "FingerState",
    "GraspMetrics",
    "MetricMeans",
    "MetricsSummary",
    "Naturalness",
    "NaturalnessConfig",
    "PenetrationDepth",
    "PenetrationVolume",
    "SimulationParams",
    "VhacdParams",
    "clean_object_mesh",
    "default_vhacd_cache_dir",
    "displacement_spread",
    "evaluate_grasp",
    "naturalness_from_mano",
    "penetration_depth",
    "penetration_volume",
    "prepare_hand_mesh",
    "summarize",
    "summarize_naturalness",
]
