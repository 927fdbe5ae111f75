"""What the service returns, as numpy arrays.

Frames and units: vertices, joints and trajectories are in the request's frame and ``units``;
MANO parameters are metric (``mano_units`` "m") in the request's axes and origin.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

FINGERS = ("none", "thumb", "index", "middle", "ring", "pinky")


def _arr(x, dtype=np.float64):
    return None if x is None else np.asarray(x, dtype=dtype)


@dataclass
class Candidate:
    rank: int
    sample: int
    direction: int
    mano: dict[str, np.ndarray]
    energies: dict[str, float]
    classifier_probability: float | None
    penetrating_points: int
    tip_distance_mm: dict[str, float]
    #: p(holds in all six directions) from the service's hold head (None without one).
    hold_probability: float | None = None
    #: The lowest vertex's height above the support plane, request units (None without one).
    plane_clearance: float | None = None
    #: The hand's distance to the avoid region, request units (None without one).
    avoid_clearance: float | None = None
    #: (V, 3) request units: a distinct grasp's vertices, when they were asked for.
    vertices: np.ndarray | None = None
    #: Its index among the candidates (distinct grasps only).
    index: int | None = None
    #: With evaluate: its figures (success, volume_cm3, strict_success, hold_directions, epsilon, ...).
    evaluation: dict | None = None

    @classmethod
    def from_json(cls, c: dict) -> Candidate:
        return cls(
            c["rank"],
            c["sample"],
            c["direction"],
            {k: _arr(v) for k, v in c["mano"].items()},
            c["energies"],
            c.get("classifier_probability"),
            c["penetrating_points"],
            c["tip_distance_mm"],
            c.get("hold_probability"),
            c.get("plane_clearance"),
            c.get("avoid_clearance"),
            _arr(c.get("vertices")),
            c.get("candidate"),
            c.get("evaluation"),
        )


@dataclass
class GraspResult:
    """global_orient (3,), hand_pose (45,) axis-angle, transl (3,) metres, betas (10,);
    vertices (V, 3), faces (F, 3), joints (21, 3) when asked; contact_map (N,) labels 0..5;
    grasps: the distinct grasps asked for with n_grasps, best first; diversity: how different
    they are (tip_spread, cluster_entropy, cluster_size); hand_model["side"]: "right" or "left"."""

    job_id: str
    global_orient: np.ndarray
    hand_pose: np.ndarray
    transl: np.ndarray
    betas: np.ndarray
    hand_model: dict[str, str]
    units: str
    contact_map: np.ndarray
    contact_source: str
    candidates: list[Candidate]
    timings: dict[str, float]
    notes: list[str]
    finger_weights: dict[str, float]
    vertices: np.ndarray | None = None
    faces: np.ndarray | None = None
    joints: np.ndarray | None = None
    trajectory: np.ndarray | None = None
    #: The answer's lowest vertex above the support plane, request units (None without one).
    plane_clearance: float | None = None
    avoid_clearance: float | None = None
    grasps: list[Candidate] = field(default_factory=list)
    diversity: dict[str, float] | None = None
    #: With evaluate: the answer's figures under the paper's protocol, the hold test and force closure.
    evaluation: dict | None = None
    raw: dict = field(default_factory=dict, repr=False)

    @classmethod
    def from_json(cls, job_id: str, r: dict) -> GraspResult:
        m = r["mano"]
        return cls(
            job_id=job_id,
            global_orient=_arr(m["global_orient"]),
            hand_pose=_arr(m["hand_pose"]),
            transl=_arr(m["transl"]),
            betas=_arr(m["betas"]),
            hand_model=dict(r["hand_model"]),
            units=r["units"],
            contact_map=_arr(r["contact_map"]["labels"], np.int64),
            contact_source=r["contact_map"]["source"],
            candidates=[Candidate.from_json(c) for c in r["candidates"]],
            timings=dict(r.get("timings", {})),
            notes=list(r.get("notes", [])),
            finger_weights=dict(r.get("finger_weights", {})),
            vertices=_arr(r.get("vertices")),
            faces=_arr(r.get("faces"), np.int64),
            joints=_arr(r.get("joints")),
            trajectory=_arr(r.get("trajectory"), np.float32),
            plane_clearance=r.get("plane_clearance"),
            avoid_clearance=r.get("avoid_clearance"),
            grasps=[Candidate.from_json(g) for g in r.get("grasps") or ()],
            diversity=r.get("diversity"),
            evaluation=r.get("evaluation"),
            raw=r,
        )

    @property
    def side(self) -> str:
        """'right' or 'left': the hand these grasps are for."""
        return self.hand_model.get("side", "right")

    @property
    def mano(self) -> dict[str, np.ndarray]:
        """The four MANO inputs, ready for any MANO layer of this hand model."""
        return {
            "global_orient": self.global_orient,
            "hand_pose": self.hand_pose,
            "betas": self.betas,
            "transl": self.transl,
        }

    def to_dict(self) -> dict:
        """The service's result as JSON-ready values, with the job id."""
        return dict(self.raw, job_id=self.job_id)

    def save_json(self, path) -> Path:
        p = Path(path)
        p.write_text(json.dumps(self.to_dict(), indent=1))
        return p

    def to_obj(self, grasp: int | None = None) -> str:
        """The chosen hand (or ``grasps[grasp]``) as Wavefront OBJ text (needs vertices and faces:
        the default grasp() asks)."""
        vertices = self.vertices if grasp is None else self.grasps[grasp].vertices
        if vertices is None or self.faces is None:
            raise ValueError("this result has no vertices or faces: ask for them (vertices=True, faces=True)")
        lines = [
            f"# GrainGrasp hand, model {self.hand_model.get('name')} {self.hand_model.get('hash')}, "
            f"{self.side}, units {self.units}"
        ]
        lines += [f"v {x:.6f} {y:.6f} {z:.6f}" for x, y, z in vertices]
        lines += [f"f {a + 1} {b + 1} {c + 1}" for a, b, c in self.faces]
        return "\n".join(lines) + "\n"

    def save_obj(self, path) -> Path:
        """Write :meth:`to_obj` to ``path``."""
        p = Path(path)
        p.write_text(self.to_obj())
        return p


@dataclass
class ContactMaps:
    """labels: (n_samples, N) int64, 0 none, 1 thumb .. 5 pinky (names in ``fingers``)."""

    labels: np.ndarray
    source: str
    seed: int
    notes: list[str]
    hand_model: dict[str, str]
    fingers: tuple[str, ...] = FINGERS

    @classmethod
    def from_json(cls, r: dict) -> ContactMaps:
        return cls(
            np.asarray(r["labels"], dtype=np.int64),
            r["source"],
            r["seed"],
            list(r.get("notes", [])),
            dict(r.get("hand_model", {})),
            tuple(r.get("fingers", FINGERS)),
        )


@dataclass
class Job:
    """A job as the service reports it; ``progress`` is the fraction done (0..1) or None."""

    id: str
    state: str
    attempts: int
    progress: float | None
    error: dict | None
    raw: dict = field(default_factory=dict, repr=False)

    @classmethod
    def from_json(cls, j: dict) -> Job:
        p = j.get("progress")
        return cls(
            j["id"], j["state"], j.get("attempts", 0), None if p is None else p.get("fraction"), j.get("error"), j
        )

    @property
    def done(self) -> bool:
        return self.state in ("succeeded", "failed", "cancelled")
