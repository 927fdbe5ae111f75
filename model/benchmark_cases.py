"""The benchmark's fixed case set: real household objects first, then the built-in shapes, each
object with one fixed pose (and for built-in shapes one random scale).

No method's outcome decides which objects are in. The list is built from the splits and the
objects' sizes only, in three groups that every report keeps apart (:data:`GROUPS`):

* ``real``: one object per family of the real-object test split (:mod:`model.objects.real_source`;
  a family is one shape in several colours or prints), at its real size: the headline;
* ``shapes``: every named object and primitive of the built-in test split (few, each a different
  shape);
* ``blobs``: :data:`DEFAULT_BLOBS` random blobs of the built-in test split at evenly spaced ranks of
  their largest extent, a minority row.

Each case's seed is a hash of the list's name and the object id; from it the data engine's
:func:`~model.data.engine.posed_object` draws the pose (and a built-in shape's scale, 0.8-1.2x
log-uniform), so a case is the same on every machine. A case is ``large_or_thin`` when, at its
benchmark size, its largest extent is over :data:`LARGE_M` or its smallest under :data:`THIN_M`:
the books, boxes, plates and pans a hand cannot close around, reported as a row of their own.

The list is committed (``model/benchmark_cases.json``) and ``graingrasp bench grasp`` uses it by
default; ``graingrasp bench cases`` regenerates it (it loads every test object, the real ones from
their folder).
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np

from .errors import InputError

CASES_PATH = Path(__file__).with_name("benchmark_cases.json")
CASE_SET = "unbiased-v2"
DEFAULT_BLOBS = 12
#: The groups of cases, in report order.
GROUPS = ("real", "shapes", "blobs")
LARGE_M = 0.15
THIN_M = 0.02


def case_seed(case_set: str, object_id: str) -> int:
    """A 31-bit seed from the case set's name and the object id (stable across runs and machines)."""
    h = hashlib.sha256(f"{case_set}:{object_id}".encode()).digest()
    return int.from_bytes(h[:4], "little") & 0x7FFFFFFF


def stratified_objects(ids: Sequence[str], extent_m: Callable[[str], float], blobs: int) -> list[str]:
    """Every non-blob built-in id, then ``blobs`` random blobs at evenly spaced ranks of their size.

    ids: test-split object ids; extent_m: an object's largest bounding-box extent, metres.
    """
    named = [i for i in ids if not i.startswith("pb/random_")]
    pool = sorted((i for i in ids if i.startswith("pb/random_")), key=lambda i: (extent_m(i), i))
    if blobs > len(pool):
        raise InputError(f"asked for {blobs} blobs, the split has {len(pool)}", "blobs")
    ranks = np.unique(np.round(np.linspace(0, len(pool) - 1, blobs)).astype(int)) if blobs else []
    return named + [pool[r] for r in ranks]


def group_of_case(object_id: str) -> str:
    """The report group of an object id (:data:`GROUPS`)."""
    if object_id.startswith("real/"):
        return "real"
    return "blobs" if object_id.startswith("pb/random_") else "shapes"


def one_per_family(ids: Sequence[str]) -> list[str]:
    """The first real object id of each family, in the given order."""
    from .objects.real_source import real_objects

    table, seen, out = real_objects(), set(), []
    for i in ids:
        if table[i].family not in seen:
            seen.add(table[i].family)
            out.append(i)
    return out


def build_case_list(blobs: int = DEFAULT_BLOBS, case_set: str = CASE_SET) -> dict:
    """The case list as committed: {"name", "rule", "cases": [{"object_id", "group", "seed",
    "extent_m", "smallest_m", "large_or_thin"}]}; extents are at the case's benchmark size."""
    from .data.engine import posed_object
    from .objects import load_object, object_ids

    real = one_per_family(object_ids("test", "real"))
    builtin = object_ids("test")
    largest = {i: float(np.max(load_object(i).extents)) for i in builtin}
    chosen = real + stratified_objects(builtin, largest.__getitem__, blobs)
    cases = []
    for i in chosen:
        seed = case_seed(case_set, i)
        e = np.sort(load_object(i).extents) * posed_object(i, seed, 1)[3]
        cases.append(
            {
                "object_id": i,
                "group": group_of_case(i),
                "seed": seed,
                "extent_m": round(float(e[2]), 5),
                "smallest_m": round(float(e[0]), 5),
                "large_or_thin": bool(e[2] > LARGE_M or e[0] < THIN_M),
            }
        )
    return {
        "name": case_set,
        "rule": (
            "real: the first object of each family of the real-object test split, at real size; shapes: every "
            "named object and primitive of the built-in test split; blobs: random blobs of that split at evenly "
            "spaced ranks of their largest extent; seed = sha256(name:object_id); pose (and a built-in shape's "
            f"scale) from the data engine's posed_object(object_id, seed); large_or_thin: largest extent > "
            f"{LARGE_M} m or smallest < {THIN_M} m at that size"
        ),
        "cases": cases,
    }


def case_groups(path: Path | str = CASES_PATH) -> dict[str, dict]:
    """object_id -> {"group", "large_or_thin"} of a committed list (objects not in it: by their id)."""
    p = Path(path)
    if not p.is_file():
        return {}
    return {
        c["object_id"]: {
            "group": c.get("group", group_of_case(c["object_id"])),
            "large_or_thin": c.get("large_or_thin"),
        }
        for c in json.loads(p.read_text())["cases"]
    }


def load_case_list(path: Path | str = CASES_PATH) -> list[tuple[str, int]]:
    """(object_id, seed) of every case in a committed list."""
    p = Path(path)
    if not p.is_file():
        raise InputError(f"no case list at {p} (make one with `graingrasp bench cases --out {p}`)", "cases")
    return [(c["object_id"], int(c["seed"])) for c in json.loads(p.read_text())["cases"]]
