"""The catalogue: every graspable object by id, as an :class:`ObjectSpec` saying how to build it.

Ids name their source: ``pb/random_NNN`` (pybullet's random blobs), ``pb/<name>`` (named
pybullet_data objects), ``prim/<kind>_<size>mm`` (trimesh primitives) and ``real/<collection>/<name>``
(real household meshes read from a folder, :mod:`model.objects.real_source`). :func:`catalogue`
holds the built-in sources, :func:`real_catalogue` the real ones. Building either reads no mesh;
:func:`model.objects.load.load_object` does.
"""

from __future__ import annotations

import difflib
from dataclasses import dataclass
from functools import cache

from model.errors import InputError

from .primitives import Primitive, primitive_family
from .pybullet_source import EXCLUDED_RANDOM, NAMED, RANDOM_COUNT
from .real_source import real_objects

SOURCES = ("pybullet_random", "pybullet_named", "primitive", "real")
#: Which sources a listing draws from: "builtin" (no file outside the installed packages), "real"
#: (the household meshes of :mod:`model.objects.real_source`, read from a folder) or "everything".
GROUPS = ("builtin", "real", "everything")


@dataclass(frozen=True)
class ObjectSpec:
    """How to build one object.

    object_id: the catalogue key. source: one of :data:`SOURCES`. mesh_path / urdf_path: files
    relative to the ``pybullet_data`` folder (None for primitives; urdf_path None when the scale is
    given). scale: file units -> metres, None when it is read from the URDF's ``<mesh scale>``;
    factor: multiplies that scale. target_extent: when set, the mesh is scaled uniformly so that its
    largest bounding-box extent is this many metres (instead of scale and factor). primitive: the
    shape of a primitive. assembly: "single", "convex_union" or "components" (see
    ``model.objects.pybullet_source.NamedSource``). watertight: the loaded mesh is closed and
    edge-manifold (``trimesh.Trimesh.is_watertight``), so every inside test works; closed: it bounds
    a volume, so a winding-number inside test (``model.geometry.winding``) works even where a seam
    keeps a sub-micrometre crack (the convex unions); neither for the mug, whose handle is an open
    tube. note: why it is in the catalogue and sized so.
    """

    object_id: str
    source: str
    mesh_path: str | None = None
    urdf_path: str | None = None
    scale: float | None = None
    factor: float = 1.0
    target_extent: float | None = None
    primitive: Primitive | None = None
    assembly: str = "single"
    watertight: bool = True
    closed: bool = True
    note: str = ""


def random_id(number: str) -> str:
    """The object id of random blob NNN."""
    return f"pb/random_{number}"


@cache
def catalogue() -> dict[str, ObjectSpec]:
    """All objects by id, in a fixed order: random blobs, named objects, primitives."""
    specs: list[ObjectSpec] = []
    for i in range(RANDOM_COUNT):
        number = f"{i:03d}"
        if number in EXCLUDED_RANDOM:
            continue
        specs.append(
            ObjectSpec(
                random_id(number),
                "pybullet_random",
                mesh_path=f"random_urdfs/{number}/{number}.obj",
                urdf_path=f"random_urdfs/{number}/{number}.urdf",
                assembly="convex_union",
                watertight=False,
                closed=True,
                note="random blob at its URDF scale, convex hulls merged into their outer surface",
            )
        )
    for n in NAMED:
        specs.append(
            ObjectSpec(
                f"pb/{n.name}",
                "pybullet_named",
                mesh_path=n.mesh,
                urdf_path=n.urdf,
                scale=n.scale,
                factor=n.factor,
                target_extent=n.target_extent,
                assembly=n.assembly,
                watertight=n.watertight,
                closed=n.closed,
                note=n.why,
            )
        )
    for p in primitive_family():
        specs.append(ObjectSpec(p.object_id, "primitive", primitive=p, note=f"trimesh {p.kind}"))
    return {s.object_id: s for s in specs}


@cache
def real_catalogue() -> dict[str, ObjectSpec]:
    """The real household objects by id, in their table's order; ``mesh_path`` is relative to the
    real-objects folder, at real size (scale 1), open unless the scan is watertight."""
    return {
        r.object_id: ObjectSpec(
            r.object_id,
            "real",
            mesh_path=r.file,
            scale=1.0,
            watertight=r.watertight,
            closed=r.watertight,
            note=f"real {r.kind}: {r.what}",
        )  # fmt: skip
        for r in real_objects().values()
    }


def specs_of(group: str = "everything") -> dict[str, ObjectSpec]:
    """The specs of one of :data:`GROUPS`."""
    if group not in GROUPS:
        raise InputError(f"group must be one of {GROUPS}, got {group!r}", "group")
    if group == "builtin":
        return catalogue()
    if group == "real":
        return real_catalogue()
    return {**catalogue(), **real_catalogue()}


def get_spec(object_id: str) -> ObjectSpec:
    """The spec of an object id; InputError naming the id (and near misses) when it is unknown."""
    specs = specs_of("everything")
    if not isinstance(object_id, str) or object_id not in specs:
        near = difflib.get_close_matches(str(object_id), list(specs), n=3)
        hint = f" (did you mean {', '.join(near)}?)" if near else ""
        raise InputError(
            f"unknown object id {object_id!r}{hint}; list the ids with "
            "model.objects.object_ids('all' | 'train' | 'test', group)",
            "object_id",
        )
    return specs[object_id]
