"""Real household objects: scans and printed-object meshes a user keeps outside the project.

The meshes are not ours to ship (see ``../shared/objects/README.md``): the project commits only
their names, what they are, and a fixed split (``real_objects.json``); the meshes are read from a
folder at run time. That folder is, in order, the ``root`` a caller passes, the environment
variable :data:`ROOT_ENV`, or ``../shared/objects`` beside the checkout. Ids are
``real/<collection>/<name>``, e.g. ``real/contactdb/mug``.

Each object is a binary PLY in metres at its real size (largest extent 7-39 cm) in its source's
frame. Most scans are not watertight, so the catalogue marks them open and consumers use surface
samples and normals, or the winding number, never a ray-parity inside test.

The split is by object family: meshes that are the same shape in another colour or print (four
round plates, three cups, three copies of one book) share a family and a side of the split, so no
test object has its twin in training. Within each kind (cup, bottle, plate, ...) families are
ordered by SHA-256 of ``"<salt>:<family>"`` and taken into test until the kind holds
:data:`TEST_FRACTION` of its objects there (at least one family per kind).
"""

from __future__ import annotations

import hashlib
import json
import os
from dataclasses import dataclass
from functools import cache
from pathlib import Path

from model.errors import InputError

TABLE_PATH = Path(__file__).with_name("real_objects.json")
ROOT_ENV = "GRAINGRASP_REAL_OBJECTS"
SPLIT_SALT = "graingrasp-real-v1"
TEST_FRACTION = 0.27
PREFIX = "real/"


@dataclass(frozen=True)
class RealObject:
    """One real object as listed: object_id (``real/<collection>/<name>``); file: the PLY relative to
    the objects folder; kind: what family of household things (cup, bottle, box, ...); what: in
    words; family: objects of one shape share it; watertight: closed and edge-manifold as shipped;
    extents_m: bounding-box extents in the source frame, metres; split: "train" or "test"."""

    object_id: str
    file: str
    kind: str
    what: str
    family: str
    watertight: bool
    extents_m: tuple[float, float, float]
    split: str


def default_root() -> Path:
    """``../shared/objects`` beside the checkout (the folder the project's developers have)."""
    return Path(__file__).resolve().parents[3] / "shared" / "objects"


def real_root(root: str | os.PathLike[str] | None = None) -> Path:
    """The folder of real-object meshes: root, else $GRAINGRASP_REAL_OBJECTS, else :func:`default_root`."""
    if root is not None:
        return Path(root)
    env = os.environ.get(ROOT_ENV)
    return Path(env) if env else default_root()


@cache
def real_objects() -> dict[str, RealObject]:
    """Every listed real object by id, in the table's order (reads the committed table only)."""
    table = json.loads(TABLE_PATH.read_text())
    out = {}
    for o in table["objects"]:
        r = RealObject(
            o["object_id"], o["file"], o["kind"], o["what"], o["family"], bool(o["watertight"]),
            tuple(float(x) for x in o["extents_m"]), o["split"],
        )  # fmt: skip
        out[r.object_id] = r
    return out


def assign_split(entries: list[dict], salt: str = SPLIT_SALT, fraction: float = TEST_FRACTION) -> dict[str, str]:
    """object_id -> "train" | "test" from each entry's "kind" and "family" alone (see the module doc)."""
    kinds: dict[str, dict[str, list[str]]] = {}
    for e in entries:
        kinds.setdefault(e["kind"], {}).setdefault(e["family"], []).append(e["object_id"])
    split = {}
    for families in kinds.values():
        n = sum(len(ids) for ids in families.values())
        order = sorted(families, key=lambda f: hashlib.sha256(f"{salt}:{f}".encode()).hexdigest())
        taken = 0
        for i, fam in enumerate(order):
            side = "test" if i == 0 or taken + len(families[fam]) <= round(fraction * n) else "train"
            taken += len(families[fam]) if side == "test" else 0
            for oid in families[fam]:
                split[oid] = side
    return split


def object_path(object_id: str, root: str | os.PathLike[str] | None = None) -> Path:
    """The mesh file of a real object; InputError naming the folder and how to point at it when absent."""
    obj = real_objects()[object_id]
    folder = real_root(root)
    path = folder / obj.file
    if not path.is_file():
        raise InputError(
            f"real object {object_id!r}: no mesh at {path} (point ${ROOT_ENV} at the folder of real-object "
            "meshes, e.g. ../shared/objects)",
            "object_id",
        )
    return path
