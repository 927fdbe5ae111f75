"""What a grasp job is, independent of the protocol that brought it (HTTP or gRPC).

A :class:`GraspSpec` is built by an adapter from its request, checked completely by
:func:`check_grasp` before the job is accepted (so bad input never reaches a worker), stored in
the job store and handed to a worker. Points are in the caller's frame and ``units``.
"""

from __future__ import annotations

import io
import json
from dataclasses import asdict, dataclass, field

import numpy as np

from model.cloud_options import CloudOptions
from model.contact.regions import PointRegion, allowed_points, avoid_mask, contact_mask
from model.dcog.config import DCoGConfig
from model.dcog.inputs import unit_scale, validate_cloud, validate_contact_map
from model.dcog.object_size import object_size, size_notes
from model.dcog.scene import Scene, SupportPlane
from model.errors import InputError
from model.evaluation.inputs import validate_mesh
from model.hand.mirror import SIDES
from model.hand.topology import FINGERS
from model.ranking import MAX_GRASPS, maps_at_most

from ..settings import Settings

#: Hand vertices are kept every this many iterations when a trajectory is asked for.
TRAJECTORY_EVERY = 10


@dataclass(frozen=True)
class ReturnOptions:
    """What a result carries beyond MANO parameters: the chosen hand's vertices (V, 3), the hand's
    faces (F, 3), its 21 keypoints (16 joints then 5 fingertips), and its trajectory (T, V, 3)."""

    vertices: bool = False
    faces: bool = False
    joints: bool = False
    trajectory: bool = False

    def trim(self, result: dict, faces: np.ndarray) -> dict:
        """A stored result (:func:`service.jobs.execute.result_dict`) with only the asked-for
        arrays: the others None, and ``faces`` (F, 3) the hand's when asked for. Every adapter
        sends this form."""
        out = dict(result)
        for name in ("vertices", "joints", "trajectory"):
            if not getattr(self, name):
                out[name] = None
        if not self.vertices and out.get("grasps"):
            out["grasps"] = [dict(g, vertices=None) for g in out["grasps"]]
        out["faces"] = np.asarray(faces).astype(int).tolist() if self.faces else None
        return out


@dataclass(frozen=True)
class GraspSpec:
    """points: (N, 3) float64, caller frame and ``units``; contact_map: (N,) int64 labels 0..5
    (optimization only) or None (maps drawn from the CVAE, ``n_samples`` of them, each optimized);
    finger_weights: thumb..pinky factors on E_dis; scene: a support plane and the camera, in the
    points' frame and units (:class:`model.dcog.scene.Scene`); remove_outliers: drop statistical
    outliers before grasping; contact_region / avoid_region: where fingertips must touch and what
    the hand keeps 5 mm from (:mod:`model.contact.regions`), or None; hand: 'right' or 'left';
    n_grasps: how many distinct grasps the result lists."""

    points: np.ndarray
    units: str = "m"
    contact_map: np.ndarray | None = None
    n_samples: int = 1
    finger_weights: tuple[float, float, float, float, float] = (1.0, 1.0, 1.0, 1.0, 1.0)
    directions: int = 6
    iterations: int = 300
    seed: int = 0
    returns: ReturnOptions = field(default_factory=ReturnOptions)
    scene: Scene = field(default_factory=Scene)
    remove_outliers: bool = True
    #: What reading the input found (a depth image's table and object), for the result's notes.
    notes: tuple[str, ...] = ()
    contact_region: PointRegion | None = None
    avoid_region: PointRegion | None = None
    hand: str = "right"
    n_grasps: int = 1
    #: Score the grasps against ``mesh`` (vertices (V, 3) in ``units``, faces (F, 3)) in the worker.
    evaluate: bool = False
    mesh: tuple[np.ndarray, np.ndarray] | None = None

    def cloud_options(self) -> CloudOptions:
        """The scene, regions and outlier choice as the pipeline reads them."""
        scene = None if self.scene.empty else self.scene
        return CloudOptions(scene, self.contact_region, self.avoid_region, self.remove_outliers)

    def config(self) -> DCoGConfig:
        """DCoG's options; raises InputError for out-of-range values."""
        return DCoGConfig(
            iterations=self.iterations,
            directions=self.directions,
            seed=self.seed,
            finger_weights=tuple(float(w) for w in self.finger_weights),
            trajectory_every=TRAJECTORY_EVERY if self.returns.trajectory else 0,
        )

    # --- the stored form: options as JSON, arrays as .npy bytes ---
    def options_json(self) -> str:
        opts = {k: getattr(self, k) for k in ("units", "n_samples", "directions", "iterations", "seed")}
        opts["finger_weights"] = list(self.finger_weights)
        opts["returns"] = asdict(self.returns)
        opts["scene"] = self.scene.to_json()
        opts["remove_outliers"] = self.remove_outliers
        opts["notes"] = list(self.notes)
        for name in ("contact_region", "avoid_region"):
            region = getattr(self, name)
            opts[name] = None if region is None else region.to_json()
        opts["hand"], opts["n_grasps"], opts["evaluate"] = self.hand, self.n_grasps, self.evaluate
        opts["max_maps"] = self.max_maps
        return json.dumps(opts)

    def arrays(self) -> tuple[bytes, bytes | None]:
        """(the points as .npy bytes, or .npz with the mesh to evaluate against beside them; the
        contact map as .npy or None): the stored form every backend keeps."""
        cmap = None if self.contact_map is None else _npy(self.contact_map)
        if self.mesh is None:
            return _npy(self.points.astype(np.float64)), cmap
        buf = io.BytesIO()
        np.savez(buf, points=self.points.astype(np.float64), mesh_vertices=self.mesh[0], mesh_faces=self.mesh[1])
        return buf.getvalue(), cmap

    @property
    def max_maps(self) -> int:
        """The most maps the job may grasp: n_samples, or 2 for one drawn map of a whole cloud
        (:func:`model.ranking.maps_at_most`)."""
        return maps_at_most(self.n_samples, self.contact_map is not None, self.scene.camera is not None)

    @property
    def total_iterations(self) -> int:
        """The job's work as progress counts it: DCoG iterations over every map it may grasp."""
        return self.max_maps * self.iterations

    @staticmethod
    def returns_from(options: str) -> ReturnOptions:
        return ReturnOptions(**json.loads(options)["returns"])

    @staticmethod
    def total_iterations_from(options: str) -> int:
        o = json.loads(options)
        return o.get("max_maps", o["n_samples"]) * o["iterations"]  # stored before max_maps: n_samples

    @classmethod
    def from_stored(cls, options: str, points: bytes, contact_map: bytes | None) -> GraspSpec:
        o = json.loads(options)
        stored = np.load(io.BytesIO(points), allow_pickle=False)
        mesh = None
        if isinstance(stored, np.lib.npyio.NpzFile):
            with stored:
                stored, mesh = stored["points"], (stored["mesh_vertices"], stored["mesh_faces"])
        return cls(
            points=stored,
            mesh=mesh,
            evaluate=o.get("evaluate", False),
            contact_map=None if contact_map is None else np.load(io.BytesIO(contact_map), allow_pickle=False),
            units=o["units"],
            n_samples=o["n_samples"],
            finger_weights=tuple(o["finger_weights"]),
            directions=o["directions"],
            iterations=o["iterations"],
            seed=o["seed"],
            returns=ReturnOptions(**o["returns"]),
            # Jobs stored before these options existed had neither.
            scene=Scene.from_json(o.get("scene")),
            remove_outliers=o.get("remove_outliers", True),
            notes=tuple(o.get("notes", ())),
            contact_region=region_from(o.get("contact_region"), "contact_region"),
            avoid_region=region_from(o.get("avoid_region"), "avoid_region"),
            hand=o.get("hand", "right"),
            n_grasps=o.get("n_grasps", 1),
        )


def _npy(a: np.ndarray) -> bytes:
    buf = io.BytesIO()
    np.save(buf, np.ascontiguousarray(a), allow_pickle=False)
    return buf.getvalue()


def check_points(points: np.ndarray, units: str, settings: Settings) -> np.ndarray:
    """The service's point limits, then the model's checks (finite, non-degenerate).

    Returns the points as (N, 3) float64 in the caller's units."""
    p = np.asarray(points)
    if p.ndim != 2 or p.shape[-1] != 3:
        raise InputError(f"points must have shape (N, 3), got {p.shape}", "points")
    if not settings.min_points <= len(p) <= settings.max_points:
        raise InputError(
            f"points has {len(p)} rows; this service takes {settings.min_points}..{settings.max_points}", "points"
        )
    c, _ = validate_cloud(p, units)
    size_notes(object_size(c))  # an object too small to grasp is refused here, before it queues
    return p.astype(np.float64)


def check_grasp(spec: GraspSpec, settings: Settings) -> GraspSpec:
    """Everything a worker would reject, checked up front; returns the spec with normalised arrays."""
    pts = check_points(spec.points, spec.units, settings)
    for name, limit in (
        ("iterations", settings.max_iterations),
        ("directions", settings.max_directions),
        ("n_samples", settings.max_samples),
    ):
        value = getattr(spec, name)
        if not 1 <= value <= limit:
            raise InputError(f"{name} must be in 1..{limit} on this service, got {value}", name)
    config = spec.config()
    labels = None
    if spec.contact_map is not None:
        if spec.n_samples != 1:
            raise InputError("n_samples draws maps from the CVAE: with a given contact_map it must be 1", "n_samples")
        labels = validate_contact_map(spec.contact_map, len(pts), config.finger_weights)
    spec.scene.check(pts, spec.units)
    if spec.hand not in SIDES:
        raise InputError(f"hand must be one of {SIDES}, got {spec.hand!r}", "hand")
    if not 1 <= spec.n_grasps <= MAX_GRASPS:
        raise InputError(f"n_grasps must be in 1..{MAX_GRASPS}, got {spec.n_grasps}", "n_grasps")
    allowed_points(
        contact_mask(spec.contact_region, pts), avoid_mask(spec.avoid_region, pts), pts, unit_scale(spec.units)
    )
    mesh = None
    if spec.evaluate:
        if spec.mesh is None:
            raise InputError(
                "evaluate needs a mesh input (a .obj .ply .stl .glb file): a cloud has no surface to measure "
                "penetration on or to drop in simulation",
                "evaluate",
            )
        v, f = validate_mesh(np.asarray(spec.mesh[0]) * unit_scale(spec.units), spec.mesh[1], "file")
        mesh = (v / unit_scale(spec.units), f)
    return GraspSpec(
        points=pts,
        units=spec.units,
        contact_map=labels,
        n_samples=spec.n_samples,
        finger_weights=config.finger_weights,
        directions=spec.directions,
        iterations=spec.iterations,
        seed=spec.seed,
        returns=spec.returns,
        scene=spec.scene,
        remove_outliers=spec.remove_outliers,
        notes=spec.notes,
        contact_region=spec.contact_region,
        avoid_region=spec.avoid_region,
        hand=spec.hand,
        n_grasps=spec.n_grasps,
        evaluate=spec.evaluate,
        mesh=mesh,
    )


def region_from(value: dict | None, field: str) -> PointRegion | None:
    """A request's region ({"mask"}, {"box"} or {"sphere"}) or None; InputError naming the field."""
    return None if value is None else PointRegion.of(value, field)


def finger_weights_from(mapping: dict[str, float]) -> tuple[float, float, float, float, float]:
    """{thumb, index, middle, ring, pinky} (missing ones 1.0) -> a tuple in FINGERS."""
    unknown = set(mapping) - set(FINGERS)
    if unknown:
        raise InputError(f"unknown finger(s) {sorted(unknown)}; expected {', '.join(FINGERS)}", "finger_weights")
    return tuple(float(mapping.get(f, 1.0)) for f in FINGERS)  # type: ignore[return-value]


def scene_from(camera=None, support_plane: dict | None = None) -> Scene:
    """A request's camera [x, y, z] and support plane {"normal", "point"} as a Scene (either may be
    None); InputError naming the field for a zero normal or a non-finite value."""
    plane = None if support_plane is None else SupportPlane.of(support_plane["normal"], support_plane["point"])
    return Scene.of(plane, camera)
