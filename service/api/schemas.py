"""Request and response bodies of the HTTP API (pydantic v2). Unknown fields are refused.

Units and frames: ``points`` are in the request's ``units`` and any frame; returned vertices,
keypoints and trajectories come back in the same frame and units; MANO parameters are metric
(``mano_units`` "m") in the caller's axes and origin.
"""

from __future__ import annotations

import base64
import binascii
from typing import Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, model_validator

from model.errors import InputError
from model.hand.topology import FINGERS
from model.io.depth import DepthObject

from ..jobs.base import JobView
from ..jobs.spec import GraspSpec, ReturnOptions, finger_weights_from, region_from, scene_from

FINGER_NAMES = ("none", *FINGERS)
Units = Literal["m", "cm", "mm"]


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)


class _Cloud(_Strict):
    """A cloud as JSON numbers (``points``) or as base64 of little-endian float32 x, y, z triples
    (``points_b64``): exactly one of them."""

    points: list[tuple[float, float, float]] | None = Field(
        default=None, description="(N, 3) in `units`", examples=[[[0.01, 0.0, 0.02], [0.0, 0.03, 0.0]]]
    )
    points_b64: str | None = Field(default=None, description="base64 of N*3 little-endian float32 values")

    @model_validator(mode="after")
    def _one_cloud(self):
        if (self.points is None) == (self.points_b64 is None):
            raise ValueError("give exactly one of points and points_b64")
        return self

    def cloud(self) -> np.ndarray:
        """(N, 3) float64 in ``units``."""
        if self.points is not None:
            return np.asarray(self.points, dtype=np.float64).reshape(-1, 3)
        return decode_b64_points(self.points_b64)


def decode_b64_points(text: str) -> np.ndarray:
    try:
        raw = base64.b64decode(text, validate=True)
    except (binascii.Error, ValueError):
        raise InputError("points_b64 is not valid base64", "points_b64") from None
    if len(raw) % 12:
        raise InputError(f"points_b64 holds {len(raw)} bytes, not a multiple of 12 (3 float32 per point)", "points_b64")
    return np.frombuffer(raw, dtype="<f4").reshape(-1, 3).astype(np.float64)


def labels_array(values: list[int]) -> np.ndarray:
    """(N,) int64; integers beyond int64 (JSON allows any) are refused like any bad label."""
    try:
        return np.asarray(values, dtype=np.int64)
    except OverflowError:
        raise InputError("contact_map labels must be integers 0..5", "contact_map") from None


Vec3 = tuple[float, float, float]
CAMERA_DOC = (
    "where a one-sided cloud was seen from, in its frame and units: the unseen back is guessed by "
    "symmetry and the space behind the seen surface is kept free of the hand"
)
OUTLIERS_DOC = "drop stray points (statistical outlier removal; the notes say how many)"


Hand = Literal["right", "left"]
HAND_DOC = (
    "which hand grasps: 'left' is the right hand mirrored (or the service's MANO_LEFT model); its MANO "
    "parameters follow MANO's left-hand convention"
)


class BoxIn(_Strict):
    min: Vec3 = Field(examples=[[-0.02, -0.02, 0.0]])
    max: Vec3 = Field(examples=[[0.02, 0.02, 0.05]])


class SphereIn(_Strict):
    center: Vec3 = Field(examples=[[0.0, 0.0, 0.03]])
    radius: float = Field(examples=[0.02])


class RegionIn(_Strict):
    """Part of the object, in the cloud's frame and units: exactly one of a per-point mask, an
    axis-aligned box or a sphere."""

    mask: list[bool] | None = Field(default=None, description="one boolean per point")
    box: BoxIn | None = None
    sphere: SphereIn | None = None

    def region(self, field: str):
        """The model's region; InputError naming ``field`` (e.g. 'contact_region.box') when bad."""
        return region_from(self.model_dump(exclude_none=True), field)


CONTACT_REGION_DOC = "every fingertip's contacts lie inside it (the maps are restricted to its points)"
AVOID_REGION_DOC = "no hand vertex comes within 5 mm of its points (reported as avoid_clearance)"


class _Controls(_Strict):
    """Where to touch and which hand: options of both /contact_maps and /grasp."""

    contact_region: RegionIn | None = Field(default=None, description=CONTACT_REGION_DOC)
    avoid_region: RegionIn | None = Field(default=None, description=AVOID_REGION_DOC)
    hand: Hand = Field(default="right", description=HAND_DOC)

    def regions(self):
        """(contact, avoid) as model regions, either None."""
        return (
            None if self.contact_region is None else self.contact_region.region("contact_region"),
            None if self.avoid_region is None else self.avoid_region.region("avoid_region"),
        )


class IntrinsicsIn(_Strict):
    """A depth camera's pinhole intrinsics, pixels."""

    fx: float = Field(gt=0)
    fy: float = Field(gt=0)
    cx: float
    cy: float


class _DepthOptions(_Strict):
    """Options that go with an uploaded depth image (multipart field 'depth')."""

    intrinsics: IntrinsicsIn | None = Field(default=None, description="with a depth image: {fx, fy, cx, cy}, pixels")
    depth_units: Literal["mm", "m"] | None = Field(
        default=None, description="the depth image's units (default: mm for a PNG, m for a .npy)"
    )


class ContactMapsOptions(_Controls, _DepthOptions):
    """What a contact-map request asks besides its cloud (an upload's form fields)."""

    units: Units = "m"
    n_samples: int = Field(default=1, ge=1, le=32, description="CVAE draws of z, one map each")
    seed: int = Field(default=0, ge=0, le=2**31 - 1)
    camera: Vec3 | None = Field(default=None, description=CAMERA_DOC, examples=[[0.0, -0.4, 0.3]])
    remove_outliers: bool = Field(default=True, description=OUTLIERS_DOC)


class ContactMapsRequest(ContactMapsOptions, _Cloud):
    pass


class ContactMapsResponse(BaseModel):
    labels: list[list[int]] = Field(description="(n_samples, N): 0 none, 1 thumb, 2 index, 3 middle, 4 ring, 5 pinky")
    fingers: list[str] = Field(default=list(FINGER_NAMES), description="label -> name")
    source: str = Field(description="'cvae', or 'geometric' when the service runs without a CVAE")
    seed: int
    notes: list[str]
    hand_model: dict[str, str]


class FingerWeights(_Strict):
    """Factors on each fingertip's pull (E_dis); 0 drops the finger. Missing fingers are 1."""

    thumb: float = Field(default=1.0, ge=0, le=100)
    index: float = Field(default=1.0, ge=0, le=100)
    middle: float = Field(default=1.0, ge=0, le=100)
    ring: float = Field(default=1.0, ge=0, le=100)
    pinky: float = Field(default=1.0, ge=0, le=100)


class SupportPlaneIn(_Strict):
    """A table the object stands on, in the cloud's frame and units; the object is on the side the
    normal points to."""

    normal: Vec3 = Field(examples=[[0.0, 0.0, 1.0]])
    point: Vec3 = Field(description="any point of the plane", examples=[[0.0, 0.0, 0.0]])


class ReturnFields(_Strict):
    vertices: bool = Field(default=False, description="the chosen hand's vertices (V, 3), caller units")
    faces: bool = Field(default=False, description="the hand's triangles (F, 3)")
    joints: bool = Field(default=False, description="21 keypoints (16 MANO joints, 5 tips), caller units")
    trajectory: bool = Field(default=False, description="the chosen hand's vertices every 10 iterations")


class GraspOptions(_Controls, _DepthOptions):
    """What a grasp request asks besides its cloud (an upload's form fields)."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False, populate_by_name=True)

    units: Units = "m"
    contact_map: list[int] | None = Field(
        default=None, description="N labels 0..5 supplied by the caller: optimization only (no CVAE)"
    )
    n_samples: int = Field(
        default=1,
        ge=1,
        le=32,
        description="contact maps drawn, each optimized (with 1 and a whole cloud, a second where the first "
        "gives no natural grasp)",
    )
    finger_weights: FingerWeights = Field(default_factory=FingerWeights)
    directions: int = Field(default=6, ge=1, le=64, description="initial palm directions")
    iterations: int = Field(default=300, ge=1, le=5000)
    seed: int = Field(default=0, ge=0, le=2**31 - 1)
    camera: Vec3 | None = Field(default=None, description=CAMERA_DOC, examples=[[0.0, -0.4, 0.3]])
    support_plane: SupportPlaneIn | None = Field(
        default=None,
        description="keeps every hand vertex above it (at most 2 mm below); candidates start above it",
    )
    remove_outliers: bool = Field(default=True, description=OUTLIERS_DOC)
    n_grasps: int = Field(
        default=1,
        ge=1,
        le=16,
        description="up to this many distinct grasps (mean fingertip distance >= 2 cm), best first by the "
        "classifier; n_samples defaults to it",
    )
    evaluate: bool = Field(
        default=False,
        description="with a mesh upload: the paper's metrics, the six-direction hold test and force closure of "
        "every grasp returned, run in the worker (a few seconds each)",
    )
    return_: ReturnFields = Field(default_factory=ReturnFields, alias="return")

    def spec(
        self,
        points: np.ndarray,
        contact_map: np.ndarray | None = None,
        depth: DepthObject | None = None,
        mesh: tuple[np.ndarray, np.ndarray] | None = None,
    ) -> GraspSpec:
        """The job for ``points`` (N, 3) in ``units``; an uploaded ``contact_map`` wins over the field.
        depth: the object an uploaded depth image showed: its camera (the origin) and table plane
        are the job's unless the request gives its own; mesh: an uploaded mesh (vertices, faces),
        request units, which ``evaluate`` scores against."""
        if contact_map is None and self.contact_map is not None:
            contact_map = labels_array(self.contact_map)
        camera, plane = self.camera, None if self.support_plane is None else self.support_plane.model_dump()
        if depth is not None:
            camera, plane = depth.sensor(camera, plane)
        contact, avoid = self.regions()
        # More grasps need more candidates: one map per grasp unless the request says otherwise.
        n_samples = self.n_samples if "n_samples" in self.model_fields_set or contact_map is not None else self.n_grasps
        return GraspSpec(
            points=points,
            units=self.units,
            contact_map=contact_map,
            n_samples=n_samples,
            finger_weights=finger_weights_from(self.finger_weights.model_dump()),
            directions=self.directions,
            iterations=self.iterations,
            seed=self.seed,
            returns=ReturnOptions(**self.return_.model_dump()),
            scene=scene_from(camera, plane),
            notes=() if depth is None else tuple(depth.notes),
            remove_outliers=self.remove_outliers,
            contact_region=contact,
            avoid_region=avoid,
            hand=self.hand,
            n_grasps=self.n_grasps,
            evaluate=self.evaluate,
            mesh=mesh if self.evaluate else None,
        )


class GraspRequest(GraspOptions, _Cloud):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False, populate_by_name=True)


# --- responses ---
class Mano(BaseModel):
    global_orient: list[float] = Field(description="(3,) axis-angle about the rest root joint")
    hand_pose: list[float] = Field(description="(45,) axis-angle, 15 joints in MANO order, flat-hand convention")
    betas: list[float] = Field(description="(10,) shape")
    transl: list[float] = Field(description="(3,) metres")


class Candidate(BaseModel):
    rank: int
    sample: int = Field(description="which contact map sample it was optimized onto")
    direction: int = Field(description="which initial palm direction it started from")
    mano: Mano
    energies: dict[str, float]
    classifier_probability: float | None = Field(description="p(good grasp) from the classifier, if loaded")
    hold_probability: float | None = Field(
        default=None,
        description="p(holds in all six gravity directions within the penetration bound) from the "
        "classifier's hold head, which chooses the answer among each sample's candidates; null without one",
    )
    penetrating_points: int
    tip_distance_mm: dict[str, float]
    plane_clearance: float | None = Field(
        default=None, description="the lowest vertex's height above the support plane, request units"
    )
    avoid_clearance: float | None = Field(
        default=None, description="the hand's distance to the nearest avoid_region point, request units"
    )


class GraspOut(Candidate):
    candidate: int = Field(description="its index in candidates")
    vertices: list[list[float]] | None = Field(default=None, description="(V, 3) request units, when asked for")
    evaluation: dict | None = Field(default=None, description="with evaluate: its figures, as the result's")


class Diversity(BaseModel):
    tip_spread: float = Field(description="mean over grasp pairs of the mean fingertip distance, request units")
    cluster_entropy: float = Field(
        description="GraspTTA's entropy (nats) of k-means clusters of the grasps' 21 keypoints, k = ceil(K / 2)"
    )
    cluster_size: float = Field(description="mean distance to the cluster centre, whitened units")


class ContactMapUsed(BaseModel):
    labels: list[int]
    source: str = Field(description="'cvae', 'geometric' or 'given'")
    sample: int


class GraspResultOut(BaseModel):
    hand_model: dict[str, str]
    units: str
    mano_units: str
    mano: Mano
    chosen: dict[str, int]
    candidates: list[Candidate]
    contact_map: ContactMapUsed
    contact_maps: list[list[int]] | None = Field(
        default=None, description="every grasped map (n_samples > 1, or a second map drawn for one)"
    )
    finger_weights: dict[str, float]
    plane_clearance: float | None = Field(
        default=None, description="the answer's lowest vertex above the support plane, request units (null: none)"
    )
    avoid_clearance: float | None = Field(
        default=None, description="the answer's distance to the avoid region, request units (null: none)"
    )
    grasps: list[GraspOut] | None = Field(
        default=None, description="the distinct grasps asked for with n_grasps, best first (the answer first)"
    )
    diversity: Diversity | None = Field(default=None, description="how different the grasps are (n_grasps > 1)")
    evaluation: dict | None = Field(
        default=None,
        description="with evaluate: the answer's figures under the paper's protocol (success, volume_cm3, "
        "depth_cm, displacement_cm), the six-direction hold test (hold_directions, strict_success, "
        "hold_displacements_cm) and force closure (epsilon, force_closure); each of grasps carries its own",
    )
    timings: dict[str, float]
    notes: list[str]
    vertices: list[list[float]] | None = None
    faces: list[list[int]] | None = None
    joints: list[list[float]] | None = None
    trajectory: list[list[list[float]]] | None = None


class Progress(BaseModel):
    done: int
    total: int
    fraction: float


class JobError(BaseModel):
    type: str
    detail: str
    field: str | None = None


class JobOut(BaseModel):
    id: str
    kind: str
    state: Literal["queued", "running", "succeeded", "failed", "cancelled"]
    created_at: float = Field(description="Unix seconds")
    started_at: float | None
    finished_at: float | None
    attempts: int = Field(description="times a worker started it (a dead worker's job is started once more)")
    progress: Progress | None
    cancel_requested: bool
    error: JobError | None
    result: GraspResultOut | None
    links: dict[str, str]


def job_out(view: JobView, faces: np.ndarray) -> dict:
    """The public form of a job: the result trimmed to what the request asked for."""
    result = None if view.result is None else view.returns.trim(view.result, faces)
    prog = None
    if view.progress is not None:
        d, t = view.progress
        prog = {"done": d, "total": t, "fraction": d / t if t else 0.0}
    links = {"self": f"/jobs/{view.id}"}
    if view.state == "succeeded":
        links.update({f"hand_{x}": f"/jobs/{view.id}/hand.{x}" for x in ("obj", "ply", "glb")})
    return {
        "id": view.id,
        "kind": view.kind,
        "state": view.state,
        "created_at": view.created,
        "started_at": view.started,
        "finished_at": view.finished,
        "attempts": view.attempts,
        "progress": prog,
        "cancel_requested": view.cancel_requested,
        "error": view.error,
        "result": result,
        "links": links,
    }
