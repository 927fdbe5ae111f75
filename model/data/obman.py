"""ObMan grasps as CVAE training examples, for users who have ObMan and ShapeNetCore.v2.

ObMan (Hasson et al., CVPR 2019, "Learning joint reconstruction of hands and manipulated objects")
is the data GrainGrasp trains on. Neither ObMan nor ShapeNet may be redistributed, so nothing here
ships or downloads them: a user points the loader at their own copies and gets, per sample, the
object mesh and the 778-vertex MANO hand in one frame, and one ``grasps/*.npz`` per sample in the
format of the synthetic engine (``points``, ``labels``, ``object_id``, ``success``).

Facts relied on (read in the public code of the repositories named; none of it is copied here):

- Layout (hassony2/obman ``obman/obman.py``, hassony2/obman_train ``handobjectdatasets/obman.py``,
  hassony2/obman_render ``blender_grasps.py``): ``<obman>/<split>/meta/<idx>.pkl`` for split in
  train / val / test, ``idx`` zero-padded to 8 digits (``'{:08d}'``), next to ``rgb/<idx>.jpg``,
  ``rgb_hand/``, ``rgb_obj/``, ``segm/<idx>.png`` and ``depth/<idx>.png``. Only ``meta/`` is read.
- Meta pickles (written by obman_render in Blender's Python 3 with ``pickle.dump``) are one dict
  holding str, float, lists and numpy arrays: ``side``; ``verts_3d`` (778, 3) float32, the hand
  vertices in MANO's vertex order (SMPL+H vertices picked by ``smpl2righthand_verts``);
  ``coords_3d`` (21, 3) float32 joints ordered root, then thumb, index, middle, ring, pinky (base to
  tip, 4 each); ``coords_2d``; ``affine_transform`` (4, 4) float32, ShapeNet model -> scene;
  ``obj_path`` (an absolute path on the authors' machine,
  ``/sequoia/data2/dataset/shapenet/ShapeNetCore.v2/<class_id>/<sample_id>/models/model_normalized.obj``);
  ``obj_scale`` (``sample_scale / 1000``); ``class_id``, ``sample_id`` (ShapeNet synset and model
  ids); ``hand_pose`` (48 MANO axis-angle values: 3 global rotation then 45 joint rotations,
  absolute, i.e. a flat-hand-mean layer), ``hand_global_rot`` (its first 3), ``hand_trans`` (3,),
  ``pca_pose`` (45 PCA coefficients of ``hand_pose[3:]``), ``grasp_quality``, ``grasp_epsilon``,
  ``grasp_volume``; plus rendering data (``z``, ``trans``, ``pose``, ``shape``, ``mano_pose``,
  ``depth_min`` ..., ``bg_path``, ``sh_coeffs``, ``obj_texture``, ``obj_visibility_ratio``).
- ``hand_pose`` / ``hand_trans`` / ``pca_pose`` are the GraspIt grasp in the object's canonical
  frame (obman_render ``grasps/grasputils.py``), NOT the frame of ``verts_3d``: the render poses a
  SMPL+H body at random and moves the object by the rigid fit of the grasp's MANO joints onto the
  body's hand joints. They are returned as read; the hand geometry to use is ``verts_3d``.
- Frames and units (obman_render ``camutils.py``, ``coordutils.py``, ``mesh_manip.py``; hassony2/obman
  ``get_verts3d`` / ``get_obj_verts_faces``): ``verts_3d``, ``coords_3d`` and the object after
  ``affine_transform`` are in Blender's world frame, which is the camera frame (camera at the origin,
  identity pose, looking down -z, y up), in metres; the hand root sits 0.5-0.8 m in front of the
  camera. ObMan's loaders multiply both by ``cam_extr = diag(1, -1, -1)`` to get the OpenCV camera
  frame (x right, y down, z forward); this module does the same (a proper rotation, so a right hand
  stays a right hand). obman_train additionally converts to millimetres; this module keeps metres.
- The object: ``<shapenet>/<class_id>/<sample_id>/models/model_normalized.obj`` (ShapeNetCore.v2,
  unzipped; wmtlab/GrainGrasp ``utils/load_obman.py`` reads the same path out of the zip), or the
  ``model_normalized.pkl`` cache ``{'vertices', 'faces'}`` written next to it by hassony2/obman
  ``shapenet_cache.py`` (read by obman_train). Vertices go through ``affine_transform`` as-is in
  hassony2/obman, wmtlab/GrainGrasp and GraspTTA, i.e. the object scale is part of the transform;
  obman_train instead multiplies by ``obj_scale`` first. Both conventions are honoured: when the
  transform's own scale is ~1 while ``obj_scale`` is not, the vertices are scaled by ``obj_scale``
  first (see :func:`object_transform`).
- Side: obman_render's ``get_hand_body_info`` forces ``side = 'right'`` ("Graspit is always a right
  hand"), so every ObMan sample is a right hand. A sample that says otherwise is not ObMan as
  published, and since fingertip regions are vertex ids of the right MANO hand, it raises
  :class:`InputError` rather than being silently skipped or mislabelled.
- Annotation: wmtlab/GrainGrasp ``dataprocess.py`` samples 3,000 surface points of the transformed
  mesh and labels them from ``verts_3d`` with the fingertip vertex sets of MANO (K = 50 nearest
  points per tip vertex). Here the project's own :func:`model.contact.annotate.annotate_contacts` does
  that, with the synthetic engine's 1 cm cut by default so a finger off the object labels nothing.

Meta pickles are read by a numpy-only allow-list unpickler (built on the project's MANO unpickler):
any other global, ``os.system`` included, is refused before it can run.
"""

from __future__ import annotations

import hashlib
import io
import os
import re
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import InputError, UnsafePickleError
from ..hand.mano_pickle import _RestrictedUnpickler
from ..hand.topology import FINGERS
from .engine import ANNOTATION_MAX_DISTANCE_M

SPLITS = ("train", "val", "test")
#: MANO's vertex count: ObMan's ``verts_3d`` are the official MANO hand's vertices.
MANO_NUM_VERTICES = 778
#: ObMan's camera extrinsic: Blender camera frame -> OpenCV camera frame (hassony2/obman ``cam_extr``).
CAM_EXTR = np.diag([1.0, -1.0, -1.0])
#: Keys every meta file must hold for this loader.
REQUIRED_KEYS = ("class_id", "sample_id", "affine_transform", "verts_3d", "side")
#: Where ShapeNetCore.v2 keeps a model, relative to its root (``.obj`` first, then the ``.pkl`` cache).
MESH_TEMPLATES = ("{c}/{s}/models/model_normalized.obj", "{c}/{s}/models/model_normalized.pkl")
#: A transform whose mean singular value is within this of 1 carries no scale of its own.
UNIT_SCALE_TOLERANCE = 0.05

_SAFE_ID = re.compile(r"^[A-Za-z0-9_\-]+$")


@dataclass(frozen=True)
class ObmanSample:
    """One ObMan grasp, in the OpenCV camera frame of the render, metres, float64.

    object_vertices (V, 3) / object_faces (F, 3) int64: the ShapeNet mesh after ``affine_transform``;
    hand_vertices (778, 3): MANO's right hand in MANO's vertex order; hand_joints (21, 3) or None:
    ObMan's ``coords_3d`` (root, thumb, index, middle, ring, pinky; base to tip). hand_pose (48,),
    hand_trans (3,), pca_pose (45,): the GraspIt grasp as stored (MANO axis-angle, absolute, in the
    object's canonical frame, not this frame), each None when absent. obj_scale: ``obj_scale`` of the
    meta or None. meta_path, mesh_path: the files read.
    """

    index: str
    split: str
    class_id: str
    sample_id: str
    object_vertices: np.ndarray
    object_faces: np.ndarray
    hand_vertices: np.ndarray
    side: str
    hand_joints: np.ndarray | None
    hand_pose: np.ndarray | None
    hand_trans: np.ndarray | None
    pca_pose: np.ndarray | None
    obj_scale: float | None
    meta_path: Path
    mesh_path: Path

    @property
    def object_id(self) -> str:
        """``obman/<class_id>/<sample_id>``: the key the CVAE's train/val split groups by."""
        return f"obman/{self.class_id}/{self.sample_id}"


# --- safe unpickling -------------------------------------------------------------------------------


class _NumpyOnlyUnpickler(_RestrictedUnpickler):
    """The MANO allow-list narrowed to numpy arrays, scalars and dtypes (no chumpy, scipy, copyreg)."""

    def find_class(self, module: str, name: str) -> Any:
        if module.split(".")[0] != "numpy" and (module, name) != ("_codecs", "encode"):
            raise UnsafePickleError(
                f"refusing to load global {module}.{name}: ObMan pickles hold only dicts, lists, str, "
                "numbers and numpy arrays"
            )
        return super().find_class(module, name)


def read_pickle(path: Path, field: str) -> Any:
    """Unpickle ``path`` with the numpy-only allow-list; any refusal or corruption is an InputError."""
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise InputError(f"cannot read {path}: {exc.strerror or exc}", field) from None
    try:
        return _NumpyOnlyUnpickler(io.BytesIO(data), encoding="latin1").load()
    except UnsafePickleError as exc:
        raise InputError(f"{path}: unsafe pickle refused, nothing in it was run ({exc})", field) from exc
    except Exception as exc:  # truncated or corrupt streams raise many types
        raise InputError(f"{path} is not a readable pickle ({type(exc).__name__}: {exc})", field) from None


# --- layout ---------------------------------------------------------------------------------------


def _index_key(path: Path) -> tuple[int, int, str]:
    stem = path.stem
    return (0, int(stem), stem) if stem.isdigit() else (1, 0, stem)


def _check_dir(path: Path, field: str, what: str) -> Path:
    if not path.exists():
        raise InputError(f"{what} not found: {path}", field)
    if not path.is_dir():
        hint = " (unzip it first)" if path.suffix.lower() == ".zip" else ""
        raise InputError(f"{what} must be a folder, got the file {path}{hint}", field)
    return path


def meta_files(obman_root: str | os.PathLike[str], split: str) -> list[Path]:
    """``<obman_root>/<split>/meta/*.pkl``, sorted by sample index."""
    if split not in SPLITS:
        raise InputError(f"split must be one of {', '.join(SPLITS)}, got {split!r}", "split")
    root = _check_dir(Path(obman_root).expanduser(), "obman_root", "ObMan root")
    split_dir = root / split
    if not split_dir.is_dir():
        nested = root / "obman" / split
        hint = f"; did you mean --obman {root / 'obman'}?" if nested.is_dir() else ""
        raise InputError(f"ObMan split folder not found: {split_dir} (expected <obman>/{split}/meta/){hint}", "split")
    meta_dir = split_dir / "meta"
    if not meta_dir.is_dir():
        raise InputError(f"ObMan meta folder not found: {meta_dir} (each split holds meta/<idx>.pkl)", "split")
    return sorted((p for p in meta_dir.glob("*.pkl") if p.is_file()), key=_index_key)


def mesh_path(shapenet_root: Path, class_id: str, sample_id: str) -> Path:
    """The ShapeNetCore.v2 file of a model: ``model_normalized.obj``, else its ``.pkl`` cache."""
    candidates = [shapenet_root / t.format(c=class_id, s=sample_id) for t in MESH_TEMPLATES]
    for p in candidates:
        if p.is_file():
            return p
    hint = ""
    if (shapenet_root / "ShapeNetCore.v2" / class_id).is_dir():
        hint = f"; did you mean --shapenet {shapenet_root / 'ShapeNetCore.v2'}?"
    raise InputError(f"ShapeNet mesh not found: {candidates[0]} (nor {candidates[1].name}){hint}", "shapenet_root")


# --- meshes ---------------------------------------------------------------------------------------


def read_obj(path: Path) -> tuple[np.ndarray, np.ndarray]:
    """Vertices (V, 3) float64 in file order and triangles (F, 3) int64 of a Wavefront OBJ.

    Reads only ``v`` and ``f`` lines (materials, texture coordinates and normals are not needed);
    polygons are fanned into triangles, negative (relative) indices are resolved.
    """
    verts: list[list[str]] = []
    faces: list[tuple[int, int, int]] = []
    try:
        with open(path, encoding="utf-8", errors="replace") as f:
            for n, line in enumerate(f, start=1):
                if line.startswith(("v ", "v\t")):
                    parts = line.split()
                    if len(parts) < 4:
                        raise InputError(f"{path}:{n}: a vertex needs 3 coordinates", "shapenet_root")
                    verts.append(parts[1:4])
                elif line.startswith(("f ", "f\t")):
                    ids = []
                    for tok in line.split()[1:]:
                        i = int(tok.split("/")[0])
                        ids.append(i - 1 if i > 0 else len(verts) + i)
                    if len(ids) < 3:
                        raise InputError(f"{path}:{n}: a face needs 3 vertices", "shapenet_root")
                    faces.extend((ids[0], ids[k], ids[k + 1]) for k in range(1, len(ids) - 1))
    except OSError as exc:
        raise InputError(f"cannot read {path}: {exc.strerror or exc}", "shapenet_root") from None
    except ValueError as exc:
        raise InputError(f"{path} is not a readable OBJ file ({exc})", "shapenet_root") from None
    try:
        v = np.array(verts, dtype=np.float64).reshape(-1, 3)
    except ValueError as exc:
        raise InputError(f"{path} has a non-numeric vertex ({exc})", "shapenet_root") from None
    return v, np.array(faces, dtype=np.int64).reshape(-1, 3)


def read_mesh(path: Path) -> tuple[np.ndarray, np.ndarray]:
    """A ShapeNet model as (vertices (V, 3) float64, faces (F, 3) int64), from .obj or the .pkl cache."""
    if path.suffix == ".pkl":
        obj = read_pickle(path, "shapenet_root")
        if not isinstance(obj, dict) or "vertices" not in obj or "faces" not in obj:
            raise InputError(f"{path}: a mesh cache holds a dict with 'vertices' and 'faces'", "shapenet_root")
        try:
            v = np.asarray(obj["vertices"], dtype=np.float64).reshape(-1, 3)
            f = np.asarray(obj["faces"], dtype=np.int64).reshape(-1, 3)
        except (TypeError, ValueError) as exc:
            raise InputError(f"{path}: vertices / faces are not (N, 3) arrays ({exc})", "shapenet_root") from None
    else:
        v, f = read_obj(path)
    if len(f) == 0 or len(v) == 0:
        raise InputError(f"{path} has no triangles", "shapenet_root")
    if f.min() < 0 or f.max() >= len(v):
        raise InputError(f"{path} has faces indexing outside its {len(v)} vertices", "shapenet_root")
    if not np.isfinite(v).all():
        raise InputError(f"{path} has non-finite vertices", "shapenet_root")
    return v, f


# --- meta -----------------------------------------------------------------------------------------


def _missing(path: Path, keys: list[str]) -> InputError:
    names = ", ".join(repr(k) for k in keys)
    return InputError(f"{path}: meta has no {names} (an ObMan meta file holds {', '.join(REQUIRED_KEYS)})", "meta")


def _meta_array(meta: dict, key: str, shape: tuple[int, ...], path: Path, required: bool) -> np.ndarray | None:
    if key not in meta:
        if required:
            raise _missing(path, [key])
        return None
    try:
        a = np.asarray(meta[key], dtype=np.float64)
    except (TypeError, ValueError):
        raise InputError(f"{path}: '{key}' is not numeric", "meta") from None
    if a.size == int(np.prod(shape)) and a.shape != shape:
        a = a.reshape(shape)  # e.g. hand_trans stored as (1, 3)
    if a.shape != shape:
        raise InputError(f"{path}: '{key}' must be {shape}, got {a.shape}", "meta")
    if not np.isfinite(a).all():
        raise InputError(f"{path}: '{key}' has non-finite values", "meta")
    return a


def _meta_id(meta: dict, key: str, path: Path) -> str:
    if key not in meta:
        raise _missing(path, [key])
    value = meta[key]
    if isinstance(value, bytes):
        value = value.decode("latin1")
    if not isinstance(value, str) or not _SAFE_ID.match(value):
        raise InputError(f"{path}: '{key}' must be a ShapeNet id (letters, digits, _ or -), got {value!r}", "meta")
    return value


def object_transform(affine: np.ndarray, obj_scale: float | None) -> np.ndarray:
    """The (4, 4) model -> scene transform to apply to ShapeNet vertices.

    ``affine_transform`` already holds the object's scale in hassony2/obman and GrainGrasp's reading
    (their loaders apply it as-is); obman_train scales by ``obj_scale`` first. The transform says which:
    when its mean singular value is ~1 but ``obj_scale`` is not, the scale is prepended.
    """
    a = np.array(affine, dtype=np.float64)
    if a.shape == (3, 4):
        a = np.vstack([a, [0.0, 0.0, 0.0, 1.0]])
    s = float(np.linalg.svd(a[:3, :3], compute_uv=False).mean())
    if obj_scale is not None and abs(s - 1) < UNIT_SCALE_TOLERANCE and abs(obj_scale - 1) >= UNIT_SCALE_TOLERANCE:
        a = a @ np.diag([obj_scale, obj_scale, obj_scale, 1.0])
    return a


def _affine(meta: dict, path: Path) -> np.ndarray:
    raw = np.asarray(meta["affine_transform"], dtype=np.float64)
    if raw.shape not in ((4, 4), (3, 4)):
        raise InputError(f"{path}: 'affine_transform' must be (4, 4), got {raw.shape}", "meta")
    if not np.isfinite(raw).all():
        raise InputError(f"{path}: 'affine_transform' has non-finite values", "meta")
    if raw.shape == (4, 4) and not np.allclose(raw[3], [0, 0, 0, 1], atol=1e-6):
        raise InputError(f"{path}: 'affine_transform' is not affine (last row {raw[3].tolist()})", "meta")
    if np.linalg.det(raw[:3, :3]) <= 0:
        raise InputError(f"{path}: 'affine_transform' is singular or mirrors the object", "meta")
    return raw


def load_obman_sample(
    meta_file: str | os.PathLike[str], shapenet_root: str | os.PathLike[str], split: str
) -> ObmanSample:
    """Read one ``meta/<idx>.pkl`` and its ShapeNet mesh into an :class:`ObmanSample`."""
    path = Path(meta_file)
    root = Path(shapenet_root).expanduser()
    meta = read_pickle(path, "meta")
    if not isinstance(meta, dict):
        raise InputError(f"{path}: an ObMan meta pickle holds a dict, this one holds {type(meta).__name__}", "meta")
    missing = [k for k in REQUIRED_KEYS if k not in meta]
    if missing:
        raise _missing(path, missing)
    side = meta["side"].decode("latin1") if isinstance(meta["side"], bytes) else meta["side"]
    if side != "right":
        raise InputError(
            f"{path}: side is {side!r}; ObMan renders only right hands and fingertip regions are right-MANO "
            "vertex ids, so this is not an ObMan sample as published",
            "side",
        )
    class_id, sample_id = _meta_id(meta, "class_id", path), _meta_id(meta, "sample_id", path)
    hand = _meta_array(meta, "verts_3d", (MANO_NUM_VERTICES, 3), path, required=True)
    joints = _meta_array(meta, "coords_3d", (21, 3), path, required=False)
    obj_scale = None
    if "obj_scale" in meta:
        try:
            obj_scale = float(meta["obj_scale"])
        except (TypeError, ValueError):
            raise InputError(f"{path}: 'obj_scale' is not a number", "meta") from None
        if not (np.isfinite(obj_scale) and obj_scale > 0):
            raise InputError(f"{path}: 'obj_scale' must be > 0, got {obj_scale}", "meta")
    transform = object_transform(_affine(meta, path), obj_scale)
    _check_dir(root, "shapenet_root", "ShapeNetCore.v2 root")
    mpath = mesh_path(root, class_id, sample_id)
    verts, faces = read_mesh(mpath)
    scene = verts @ transform[:3, :3].T + transform[:3, 3]
    return ObmanSample(
        index=path.stem,
        split=split,
        class_id=class_id,
        sample_id=sample_id,
        object_vertices=scene @ CAM_EXTR.T,
        object_faces=faces,
        hand_vertices=hand @ CAM_EXTR.T,
        side=side,
        hand_joints=None if joints is None else joints @ CAM_EXTR.T,
        hand_pose=_meta_array(meta, "hand_pose", (48,), path, required=False),
        hand_trans=_meta_array(meta, "hand_trans", (3,), path, required=False),
        pca_pose=_meta_array(meta, "pca_pose", (45,), path, required=False),
        obj_scale=obj_scale,
        meta_path=path,
        mesh_path=mpath,
    )


def _check_limit(limit: int | None) -> None:
    if limit is not None and (not isinstance(limit, (int, np.integer)) or isinstance(limit, bool) or limit < 0):
        raise InputError(f"limit must be a non-negative int or None, got {limit!r}", "limit")


def iter_obman(
    obman_root: str | os.PathLike[str], shapenet_root: str | os.PathLike[str], split: str, limit: int | None = None
) -> Iterator[ObmanSample]:
    """The samples of one split, by index; ``limit`` keeps the first ones.

    The roots and split are checked when called, before any sample is read; a bad sample raises
    :class:`InputError` naming its file (ObMan samples are all right hands: see the module notes).
    """
    _check_limit(limit)
    files = meta_files(obman_root, split)[:limit]
    _check_dir(Path(shapenet_root).expanduser(), "shapenet_root", "ShapeNetCore.v2 root")
    return (load_obman_sample(path, shapenet_root, split) for path in files)


# --- contact maps ---------------------------------------------------------------------------------


def _tip_regions(tips: Any) -> dict[str, np.ndarray]:
    tips = getattr(tips, "tips", tips)  # a HandRegions works as well as its .tips
    if not isinstance(tips, Mapping) or set(tips) != set(FINGERS):
        raise InputError(f"tips must map exactly {', '.join(FINGERS)} to vertex ids", "tips")
    out = {}
    for f in FINGERS:
        ids = np.asarray(tips[f])
        if ids.ndim != 1 or len(ids) == 0 or not np.issubdtype(ids.dtype, np.integer):
            raise InputError(f"tips['{f}'] must be a non-empty 1-D array of integer vertex ids", "tips")
        if ids.min() < 0 or ids.max() >= MANO_NUM_VERTICES:
            raise InputError(
                f"tips['{f}'] has ids outside 0..{MANO_NUM_VERTICES - 1}: ObMan hands are MANO's 778 vertices, "
                "so pass the regions of a MANO model",
                "tips",
            )
        out[f] = ids.astype(np.int64)
    return out


def obman_contact_example(
    sample: ObmanSample,
    tips: Any,
    points: int = 3000,
    seed: int | np.random.Generator = 0,
    max_distance: float | None = ANNOTATION_MAX_DISTANCE_M,
) -> tuple[np.ndarray, np.ndarray]:
    """Sample the object's surface and label it from the hand (GrainGrasp Section III-A).

    tips: finger name -> MANO vertex ids (``hand_regions(load_hand_asset(MANO_RIGHT.pkl)).tips``, or
    that HandRegions itself); max_distance: metres beyond which a tip labels nothing (the engine's
    1 cm; None for the paper's uncut K nearest). Returns points (N, 3) float32 in the sample's frame
    and labels (N,) uint8 (0 none, 1 thumb .. 5 pinky). Deterministic in ``seed``.
    """
    import trimesh

    from ..contact.annotate import annotate_contacts
    from ..objects import sample_surface

    regions = _tip_regions(tips)
    mesh = trimesh.Trimesh(sample.object_vertices, sample.object_faces, process=False)
    pts = sample_surface(mesh, points, seed).points
    labels = annotate_contacts(pts, sample.hand_vertices, regions, max_distance=max_distance)
    return pts.astype(np.float32), labels.astype(np.uint8)


def sample_seed(base: int, split: str, index: str) -> int:
    """A 31-bit seed per sample, stable across runs and machines."""
    h = hashlib.sha256(f"{base}:obman:{split}:{index}".encode()).digest()
    return int.from_bytes(h[:4], "little") & 0x7FFFFFFF


def example_name(split: str, index: str) -> str:
    return f"obman_{split}_{index}.npz"


def write_obman_examples(
    obman_root: str | os.PathLike[str],
    shapenet_root: str | os.PathLike[str],
    split: str,
    out_dir: str | os.PathLike[str],
    tips: Any,
    limit: int | None = None,
    points: int = 3000,
    seed: int = 0,
    progress: Callable[[int, int], None] | None = None,
    max_distance: float | None = ANNOTATION_MAX_DISTANCE_M,
) -> dict:
    """Write ``<out_dir>/grasps/obman_<split>_<idx>.npz`` for every sample of ``split`` (first ``limit``).

    Each file holds ``points`` (N, 3) float32 metres, ``labels`` (N,) uint8, ``object_id``
    ``'obman/<class_id>/<sample_id>'``, ``success`` True, and ``split`` / ``index`` of the source. A file
    is written to a temporary name and renamed, so a killed run leaves none half-written; files already
    there are skipped unread, so a rerun resumes. ``progress(i, n)`` is called after each sample.
    Returns ``{"split", "total", "written", "skipped", "empty", "files"}`` (``empty``: written samples
    with no label, ``files``: paths relative to ``out_dir`` of this split's examples).
    """
    _check_limit(limit)
    _tip_regions(tips)  # fail before any work
    if not isinstance(seed, (int, np.integer)) or isinstance(seed, bool):
        raise InputError(f"seed must be an int, got {seed!r}", "seed")
    files = meta_files(obman_root, split)[:limit]
    _check_dir(Path(shapenet_root).expanduser(), "shapenet_root", "ShapeNetCore.v2 root")
    out = Path(out_dir).expanduser()
    grasp_dir = out / "grasps"
    grasp_dir.mkdir(parents=True, exist_ok=True)
    written = skipped = empty = 0
    rel = []
    for i, meta_file in enumerate(files, start=1):
        path = grasp_dir / example_name(split, meta_file.stem)
        rel.append(str(path.relative_to(out)))
        if path.exists():
            skipped += 1
        else:
            sample = load_obman_sample(meta_file, shapenet_root, split)
            pts, labels = obman_contact_example(
                sample, tips, points, sample_seed(int(seed), split, sample.index), max_distance=max_distance
            )
            empty += int(not labels.any())
            tmp = path.with_name(path.name + ".tmp")  # not *.npz: grasp_files() never sees a partial file
            with open(tmp, "wb") as f:
                np.savez_compressed(
                    f,
                    points=pts,
                    labels=labels,
                    object_id=np.array(sample.object_id),
                    success=np.array(True),
                    split=np.array(split),
                    index=np.array(sample.index),
                )
                f.flush()
                os.fsync(f.fileno())
            os.replace(tmp, path)
            written += 1
        if progress:
            progress(i, len(files))
    return {"split": split, "total": len(files), "written": written, "skipped": skipped, "empty": empty, "files": rel}
