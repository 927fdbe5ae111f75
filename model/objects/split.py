"""The fixed held-out test split: object ids that no training ever sees.

The split is data, ``split.json`` next to this file, written once by :func:`make_split` (``python
-m model.objects split``) and committed; :func:`object_ids` reads the file, never the function, so
adding objects to the catalogue later cannot move an object between train and test. A test proves
the file is what :func:`make_split` produces today.

Selection: within each group (the random blobs, the named objects, each primitive kind) the ids
are ordered by SHA-256 of ``"<salt>:<id>"`` and the first round(fraction * n) (at least one) are
test. A hash, not a random generator, so that the choice does not depend on numpy's streams.
"""

from __future__ import annotations

import hashlib
import json
import math
from pathlib import Path

from model.errors import InputError

from .catalogue import ObjectSpec, catalogue, real_catalogue
from .real_source import real_objects

SPLIT_PATH = Path(__file__).with_name("split.json")
SPLIT_SALT = "graingrasp-objects-v1"
TEST_FRACTION = 0.2
SPLITS = ("train", "test", "all")


def group_of(spec: ObjectSpec) -> str:
    """The stratum an object is drawn in: its source, or for primitives its kind."""
    return f"primitive/{spec.primitive.kind}" if spec.primitive is not None else spec.source


def make_split(salt: str = SPLIT_SALT, fraction: float = TEST_FRACTION) -> dict:
    """The split file's content: {"salt", "fraction", "counts": {group: [n_test, n_all]}, "test": [ids]}."""
    groups: dict[str, list[str]] = {}
    for oid, spec in catalogue().items():
        groups.setdefault(group_of(spec), []).append(oid)
    test: list[str] = []
    counts = {}
    for g, ids in groups.items():
        ranked = sorted(ids, key=lambda i: hashlib.sha256(f"{salt}:{i}".encode()).hexdigest())
        k = max(1, math.floor(fraction * len(ids) + 0.5))
        test.extend(ranked[:k])
        counts[g] = [k, len(ids)]
    return {"salt": salt, "fraction": fraction, "counts": counts, "test": sorted(test)}


def write_split(path: Path = SPLIT_PATH) -> Path:
    """Write :func:`make_split` to path (done once; the committed file is the split)."""
    path.write_text(json.dumps(make_split(), indent=1) + "\n")
    return path


def held_out_ids(path: Path = SPLIT_PATH) -> tuple[str, ...]:
    """The held-out test ids, as committed."""
    return tuple(json.loads(Path(path).read_text())["test"])


def object_ids(split: str = "all", group: str = "builtin") -> list[str]:
    """Object ids of a split, in catalogue order: "train" (all but test), "test" or "all".

    group: "builtin" (the catalogue, no file outside the installed packages), "real" (the real
    household objects, split by their own committed table) or "everything" (builtin, then real).
    """
    if split not in SPLITS:
        raise InputError(f"split must be one of {SPLITS}, got {split!r}", "split")
    if group not in ("builtin", "real", "everything"):
        raise InputError(f"group must be one of ('builtin', 'real', 'everything'), got {group!r}", "group")
    ids: list[str] = []
    if group != "real":
        held_out = set(held_out_ids())
        ids += [i for i in catalogue() if split == "all" or (i in held_out) == (split == "test")]
    if group != "builtin":
        real = real_objects()
        ids += [i for i in real_catalogue() if split == "all" or real[i].split == split]
    return ids
