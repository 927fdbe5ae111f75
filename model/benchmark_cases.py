"""The benchmark's fixed case set: a named, stratified subset of the test split, each object with
one fixed random scale and pose.

No method's outcome decides which objects are in. The list is built from the split and the
objects' sizes only: every named object and primitive of the test split (few, and each a different
shape), then random blobs stratified by size (sorted by their largest extent, taken at evenly
spaced ranks so small and large ones are both in). Each case's seed is a hash of the list's name
and the object id; from it the data engine's :func:`~model.data.engine.posed_object` draws the
scale (0.8-1.2x, log-uniform) and the pose, so a case is the same on every machine.

The list is committed (``model/benchmark_cases.json``) and ``graingrasp bench grasp`` uses it by
default; ``graingrasp bench cases`` regenerates it (about a minute: it loads every test object).
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np

from .errors import InputError

CASES_PATH = Path(__file__).with_name("benchmark_cases.json")
CASE_SET = "unbiased-v1"
DEFAULT_BLOBS = 45


def case_seed(case_set: str, object_id: str) -> int:
    """A 31-bit seed from the case set's name and the object id (stable across runs and machines)."""
    h = hashlib.sha256(f"{case_set}:{object_id}".encode()).digest()
    return int.from_bytes(h[:4], "little") & 0x7FFFFFFF


def stratified_objects(ids: Sequence[str], extent_m: Callable[[str], float], blobs: int) -> list[str]:
    """Every non-blob id, then ``blobs`` random blobs at evenly spaced ranks of their size.

    ids: test-split object ids; extent_m: an object's largest bounding-box extent, metres.
    """
    named = [i for i in ids if not i.startswith("pb/random_")]
    pool = sorted((i for i in ids if i.startswith("pb/random_")), key=lambda i: (extent_m(i), i))
    if blobs > len(pool):
        raise InputError(f"asked for {blobs} blobs, the split has {len(pool)}", "blobs")
    ranks = np.unique(np.round(np.linspace(0, len(pool) - 1, blobs)).astype(int)) if blobs else []
    return named + [pool[r] for r in ranks]


def build_case_list(blobs: int = DEFAULT_BLOBS, case_set: str = CASE_SET) -> dict:
    """The case list as committed: {"name", "rule", "cases": [{"object_id", "seed", "extent_m"}]}."""
    from .objects import load_object, object_ids

    ids = object_ids("test")
    extents = {i: float(np.max(load_object(i).extents)) for i in ids}
    chosen = stratified_objects(ids, extents.__getitem__, blobs)
    return {
        "name": case_set,
        "rule": (
            "every named object and primitive of the test split, then random blobs at evenly spaced ranks of "
            "their largest extent; seed = sha256(name:object_id); scale and pose from the data engine's "
            "posed_object(object_id, seed)"
        ),
        "cases": [{"object_id": i, "seed": case_seed(case_set, i), "extent_m": round(extents[i], 5)} for i in chosen],
    }


def load_case_list(path: Path | str = CASES_PATH) -> list[tuple[str, int]]:
    """(object_id, seed) of every case in a committed list."""
    p = Path(path)
    if not p.is_file():
        raise InputError(f"no case list at {p} (make one with `graingrasp bench cases --out {p}`)", "cases")
    return [(c["object_id"], int(c["seed"])) for c in json.loads(p.read_text())["cases"]]
