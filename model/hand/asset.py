"""MANO-format hand model data: one container for the official MANO and the built-in hand.

A :class:`HandAsset` holds the arrays of a MANO-format model in numpy, in the model's canonical
frame, metres. :func:`load_hand_asset` reads ``"builtin"`` (the open hand shipped in
``model/hand/assets``), an official/chumpy-free MANO ``.pkl`` or an ``.npz`` with the same keys.
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import os
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import HandModelError
from .mano_pickle import load_mano_pickle
from .topology import MANO_PARENTS, MANO_TIP_VERTEX_IDS, fingertip_vertex_ids

BUILTIN_NAME = "builtin"
BUILTIN_FILE = "builtin_right_hand.npz"

_REQUIRED = ("v_template", "f", "weights", "kintree_table", "J_regressor", "shapedirs", "posedirs")


@dataclass(frozen=True, eq=False)
class HandAsset:
    """Arrays of a MANO-format hand (float64, metres, canonical frame); side: 'right' or 'left'
    (a left hand is a right one mirrored in x, :mod:`.mirror`).

    v_template: (V, 3); faces: (F, 3) int64; shapedirs: (V, 3, S); posedirs: (V, 3, 9*(J-1));
    J_regressor: (J, V) dense; weights: (V, J) rows summing to 1; parents: (J,) with parents[0] = -1;
    hands_components: (45, 45) PCA basis, rows are components; hands_mean: (45,) mean hand pose,
    axis-angle; tip_vertex_ids: (5,) fingertip vertices in FINGERS order.
    """

    name: str
    v_template: np.ndarray
    faces: np.ndarray
    shapedirs: np.ndarray
    posedirs: np.ndarray
    J_regressor: np.ndarray
    weights: np.ndarray
    parents: np.ndarray
    hands_components: np.ndarray
    hands_mean: np.ndarray
    tip_vertex_ids: np.ndarray
    source: str = ""
    meta: dict[str, Any] = field(default_factory=dict)
    side: str = "right"

    @property
    def num_vertices(self) -> int:
        return int(self.v_template.shape[0])

    @property
    def num_joints(self) -> int:
        return int(self.J_regressor.shape[0])

    @functools.cached_property
    def hash(self) -> str:
        """A content hash (16 hex digits) of every array that changes the hand's geometry, computed
        once (the arrays of a loaded hand do not change)."""
        h = hashlib.sha256()
        for a in (
            self.v_template,
            self.faces,
            self.shapedirs,
            self.posedirs,
            self.J_regressor,
            self.weights,
            self.parents,
            self.hands_components,
            self.hands_mean,
        ):
            arr = np.ascontiguousarray(a, dtype=np.float32 if a.dtype.kind == "f" else np.int64)
            h.update(str(arr.shape).encode())
            h.update(arr.tobytes())
        return h.hexdigest()[:16]

    def identity(self) -> dict[str, str]:
        """``{"name", "hash", "side"}``: how results, weights files and the API name this hand."""
        return {"name": self.name, "hash": self.hash, "side": self.side}

    def rest_joints(self) -> np.ndarray:
        """(J, 3) joints of the mean-shape rest hand, metres."""
        return self.J_regressor @ self.v_template


def _as_float(d: dict[str, Any], key: str) -> np.ndarray:
    try:
        arr = np.asarray(d[key], dtype=np.float64)
    except (TypeError, ValueError):
        raise HandModelError(f"'{key}' is not a numeric array") from None
    if not np.all(np.isfinite(arr)):
        raise HandModelError(f"'{key}' contains NaN or Inf")
    return arr


def asset_from_arrays(d: dict[str, Any], name: str, source: str = "") -> HandAsset:
    """Validate MANO-format arrays (official key names) and build a :class:`HandAsset`.

    Accepts ``J_regressor`` dense or already densified, ``shapedirs`` (V, 3, S), ``posedirs``
    (V, 3, P) and optional ``hands_components`` / ``hands_mean`` (identity / zeros when absent).
    Any malformed content raises :class:`HandModelError`.
    """
    try:
        return _asset_from_arrays(d, name, source)
    except HandModelError:
        raise
    except (ValueError, TypeError, IndexError, KeyError, AttributeError) as exc:
        raise HandModelError(f"malformed MANO-format arrays ({type(exc).__name__}: {exc})") from None


def _asset_from_arrays(d: dict[str, Any], name: str, source: str = "") -> HandAsset:
    missing = [k for k in _REQUIRED if k not in d]
    if missing:
        raise HandModelError(
            f"not a MANO-format model: missing {', '.join(missing)} (expected keys {', '.join(_REQUIRED)})"
        )
    v = _as_float(d, "v_template")
    if v.ndim != 2 or v.shape[1] != 3 or v.shape[0] < 4:
        raise HandModelError(f"'v_template' must be (V, 3), got {v.shape}")
    V = v.shape[0]
    faces = np.asarray(d["f"])
    if faces.ndim != 2 or faces.shape[1] != 3 or faces.dtype.kind not in "iu":
        raise HandModelError(f"'f' must be (F, 3) integers, got {faces.shape} {faces.dtype}")
    faces = faces.astype(np.int64)
    if len(faces) == 0:
        raise HandModelError("'f' has no faces")
    if faces.min() < 0 or faces.max() >= V:
        raise HandModelError(f"'f' indexes vertices outside 0..{V - 1}")
    kin = np.asarray(d["kintree_table"])
    if kin.dtype.kind not in "iuf" or kin.ndim not in (1, 2):
        raise HandModelError(f"'kintree_table' must be a (2, 16) integer table, got {kin.shape} {kin.dtype}")
    parents = (kin[0] if kin.ndim == 2 else kin).astype(np.int64)
    J = parents.shape[0]
    if J != 16:
        raise HandModelError(f"MANO format has 16 joints, this model has {J}")
    parents = parents.copy()
    parents[0] = -1  # the official file stores 2**32-1 for the root
    if any(not (0 <= parents[j] < j) for j in range(1, J)):
        raise HandModelError("'kintree_table' is not a tree in topological order")
    if tuple(parents.tolist()) != MANO_PARENTS:
        raise HandModelError(f"'kintree_table' parents {parents.tolist()} differ from MANO's {list(MANO_PARENTS)}")
    W = _as_float(d, "weights")
    if W.shape != (V, J):
        raise HandModelError(f"'weights' must be ({V}, {J}), got {W.shape}")
    if np.abs(W.sum(1) - 1).max() > 1e-3:
        raise HandModelError("'weights' rows must sum to 1")
    Jr = _as_float(d, "J_regressor")
    if Jr.shape != (J, V):
        raise HandModelError(f"'J_regressor' must be ({J}, {V}), got {Jr.shape}")
    sd = _as_float(d, "shapedirs")
    if sd.ndim != 3 or sd.shape[:2] != (V, 3):
        raise HandModelError(f"'shapedirs' must be ({V}, 3, S), got {sd.shape}")
    pd = _as_float(d, "posedirs")
    if pd.shape != (V, 3, 9 * (J - 1)):
        raise HandModelError(f"'posedirs' must be ({V}, 3, {9 * (J - 1)}), got {pd.shape}")
    comps = _as_float(d, "hands_components") if "hands_components" in d else np.eye(45)
    if comps.shape != (45, 45):
        raise HandModelError(f"'hands_components' must be (45, 45), got {comps.shape}")
    mean = _as_float(d, "hands_mean") if "hands_mean" in d else np.zeros(45)
    if mean.shape != (45,):
        raise HandModelError(f"'hands_mean' must be (45,), got {mean.shape}")
    if "tip_vertex_ids" in d:
        tips = np.asarray(d["tip_vertex_ids"], dtype=np.int64)
    elif V == 778:
        tips = np.asarray(MANO_TIP_VERTEX_IDS, dtype=np.int64)
    else:
        tips = fingertip_vertex_ids(v, W, Jr @ v)
    if tips.shape != (5,) or tips.min() < 0 or tips.max() >= V:
        raise HandModelError("'tip_vertex_ids' must be 5 vertex ids")
    meta = {}
    if "meta_json" in d:
        import json

        meta = json.loads(str(np.asarray(d["meta_json"])))
    return HandAsset(
        name=name,
        v_template=v,
        faces=faces,
        shapedirs=sd,
        posedirs=pd,
        J_regressor=Jr,
        weights=W,
        parents=parents,
        hands_components=comps,
        hands_mean=mean,
        tip_vertex_ids=tips,
        source=source,
        meta=meta,
    )


def _builtin_path() -> Path:
    return Path(str(resources.files("model.hand") / "assets" / BUILTIN_FILE))


def load_hand_asset(spec: str | os.PathLike[str] | None = BUILTIN_NAME, side: str = "right") -> HandAsset:
    """Load a hand model.

    spec: ``"builtin"`` (or None) for the shipped open hand, or a path to an official
    ``MANO_RIGHT.pkl`` / ``MANO_LEFT.pkl`` (chumpy objects are read without chumpy), a
    chumpy-free pickle, or an ``.npz`` with MANO's key names; side: which hand the file holds
    ('right' or 'left'; the built-in left hand is the built-in right one mirrored). A left file
    whose shape directions are still the right hand's in x (the official one) is corrected, and
    ``meta["notes"]`` says so. Raises :class:`HandModelError` with a one-line reason.
    """
    from .mirror import SIDES, left_shapedirs_fixed, mirror_asset

    if side not in SIDES:
        raise HandModelError(f"hand side must be one of {SIDES}, got {side!r}")
    if spec is None or str(spec) == BUILTIN_NAME:
        right = _load_builtin()
        return right if side == "right" else mirror_asset(right)
    asset = _load_file(spec)
    asset = dataclasses.replace(asset, side=side)
    asset, fixed = left_shapedirs_fixed(asset)
    if fixed:
        note = "the file's shape directions were the right hand's in x (as in the official MANO_LEFT.pkl): negated"
        asset.meta.setdefault("notes", []).append(note)
    return asset


def _load_builtin() -> HandAsset:
    path = _builtin_path()
    if not path.is_file():
        raise HandModelError(
            f"built-in hand asset missing at {path}; regenerate it with `python -m model.hand.builtin_generator`"
        )
    with np.load(path, allow_pickle=False) as z:
        return asset_from_arrays(dict(z), BUILTIN_NAME, source=str(path))


def _load_file(spec: str | os.PathLike[str]) -> HandAsset:
    path = Path(spec).expanduser()
    if not path.is_file():
        raise HandModelError(
            f"hand model file not found: {path} (expected the MANO_RIGHT.pkl from the MANO site, or an .npz)"
        )
    suffix = path.suffix.lower()
    if suffix == ".pkl":
        arrays = load_mano_pickle(path.read_bytes())
        name = "mano"
    elif suffix == ".npz":
        try:
            with np.load(path, allow_pickle=False) as z:
                arrays = dict(z)
        except ValueError as exc:
            raise HandModelError(f"{path.name}: .npz must hold plain arrays ({exc})") from None
        except Exception as exc:
            raise HandModelError(f"{path.name}: not a readable .npz ({type(exc).__name__})") from None
        name = "mano"
    else:
        raise HandModelError(f"hand model must be a .pkl or .npz file, got {path.name}")
    try:
        return asset_from_arrays(arrays, name, source=str(path))
    except HandModelError as exc:
        raise HandModelError(f"{path.name}: {exc}") from None
