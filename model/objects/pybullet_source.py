"""Meshes that ship inside the ``pybullet`` wheel (``pybullet_data``): where they are and how big.

Nothing is downloaded: ``pybullet_data.getDataPath()`` is a folder of the installed package. The
package is imported lazily, so the primitives of this catalogue work without it.

Two kinds of source:

* ``random_urdfs/NNN`` (000..999): random blobs, each a V-HACD convex decomposition (3 to 130
  touching convex hulls) whose URDF scales it by ``<mesh scale="...">`` (0.015 in all of them,
  read from the file, not assumed). At that scale the largest extent is 6-21 cm (median 12.1 cm,
  5th-95th percentile 9.1-15.2 cm), so they are used at their authored size. 25 are left out
  (:data:`EXCLUDED_RANDOM`): one with NaN vertices, 11 outside the graspable range, 13 whose
  hulls form two to five bodies millimetres apart.
* named objects, kept or left out one by one in :data:`NAMED` and :data:`EXCLUDED_NAMED`.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from model.errors import InputError

RANDOM_COUNT = 1000

#: Random blobs left out, with the reason. Sizes are bounding-box extents at the URDF scale (the
#: graspable range is ``model.objects.size``). Broken files and sizes come from
#: :func:`scan_random_urdfs` (a test re-runs it); separate bodies from ``model.objects.audit``
#: (minutes: a test re-checks a few).
EXCLUDED_RANDOM: dict[str, str] = {
    "167": "a stick: smallest extent 8.6 mm < 10 mm",
    "168": "its OBJ has NaN vertex coordinates",
    "178": "a stick: smallest extent 7.9 mm < 10 mm",
    "217": "2 separate bodies, the largest holds 73 % of the area, millimetres apart",
    "232": "2 separate bodies, the largest holds 57 % of the area, millimetres apart",
    "292": "a stick: smallest extent 8.8 mm < 10 mm",
    "295": "a flake: 0.8 x 16 x 17 mm",
    "297": "a flake: 1.5 x 16 x 17 mm",
    "357": "a stick: smallest extent 9.8 mm < 10 mm",
    "439": "2 separate bodies, the largest holds 89.8 % of the area, millimetres apart",
    "479": "2 separate bodies, the largest holds 55 % of the area, millimetres apart",
    "497": "2 separate bodies, the largest holds 78 % of the area, millimetres apart",
    "507": "a stick: smallest extent 8.8 mm < 10 mm",
    "556": "2 separate bodies, the largest holds 86 % of the area, millimetres apart",
    "578": "a stick: smallest extent 9.4 mm < 10 mm",
    "580": "2 separate bodies, the largest holds 80 % of the area, millimetres apart",
    "602": "a flake: 1.5 x 14 x 15 mm",
    "668": "2 separate bodies, the largest holds 77 % of the area, millimetres apart",
    "701": "too long: largest extent 213 mm > 200 mm",
    "781": "2 separate bodies, the largest holds 82 % of the area, millimetres apart",
    "784": "2 separate bodies, the largest holds 82 % of the area, millimetres apart",
    "815": "3 separate bodies, the largest holds 49 % of the area, millimetres apart",
    "824": "a speck: 0.5 x 7.6 x 8.0 mm",
    "840": "3 separate bodies, the largest holds 75 % of the area, millimetres apart",
    "897": "5 separate bodies, the largest holds 43 % of the area, millimetres apart",
}


@dataclass(frozen=True)
class NamedSource:
    """A named pybullet_data object and how it becomes a graspable object in metres.

    mesh: the mesh file, relative to the data root; urdf: the URDF whose ``<mesh scale>`` gives
    file units -> metres (None: ``scale`` is given); factor: multiplies that scale; target_extent:
    if set, the largest bounding-box extent after scaling, in metres (overrides the scale's size);
    assembly: "single" (one welded surface), "convex_union" (a convex decomposition merged into
    its outer surface) or "components" (several surfaces kept as they are); why: the reason it is
    kept and sized so.
    """

    name: str
    mesh: str
    why: str
    urdf: str | None = None
    scale: float | None = None
    factor: float = 1.0
    target_extent: float | None = None
    assembly: str = "single"
    watertight: bool = True
    closed: bool = True


NAMED: tuple[NamedSource, ...] = (
    NamedSource(
        name="bunny",
        mesh="bunny.obj",
        target_extent=0.12,
        why=("Stanford bunny, closed, 902 faces; no URDF, unitless (1.97 units tall): set to a 12 cm figurine"),
    ),
    NamedSource(
        name="duck",
        mesh="duck.obj",
        urdf="duck_vhacd.urdf",
        why=(
            "the visual duck; its UV seams split it into 10 open pieces, welded by position it is one "
            "closed surface (4,212 faces); duck_vhacd.urdf's scale 0.05 makes it 8.3 cm long"
        ),
    ),
    NamedSource(
        name="teddy",
        mesh="teddy2_VHACD_CHs.obj",
        urdf="teddy_vhacd.urdf",
        assembly="convex_union",
        watertight=False,
        why=(
            "teddy bear, stored only as 15 convex hulls (merged into their outer surface); "
            "teddy_vhacd.urdf's scale 0.1 makes it 9.3 cm tall (teddy_large.urdf, x30, is 2.8 m: not "
            "used)"
        ),
    ),
    NamedSource(
        name="mug",
        mesh="objects/mug.obj",
        urdf="objects/mug.urdf",
        assembly="components",
        watertight=False,
        closed=False,
        why=(
            "mug, already in metres (8.2 x 10 x 12.2 cm): a closed body and a handle tube open at both "
            "ends, the ends buried in the wall; both kept (the handle is what a grasp uses)"
        ),
    ),
    NamedSource(
        name="lego",
        mesh="lego/lego_vhacd.obj",
        urdf="lego/lego.urdf",
        factor=2.0,
        assembly="convex_union",
        watertight=False,
        why=(
            "2x2 brick: lego.obj is 34 overlapping open pieces, so its 83-hull decomposition "
            "lego_vhacd.obj is used; at lego.urdf's scale 0.1 it is 3.2 cm (below 4 cm), doubled to DUPLO "
            "size, 6.4 cm"
        ),
    ),
    NamedSource(
        name="soccerball",
        mesh="soccerball.obj",
        target_extent=0.12,
        why=(
            "panelled ball, one closed surface once welded; its URDF makes it 1 m across, a real football "
            "(22 cm) is not a one-hand grasp either: set to a 12 cm toy ball"
        ),
    ),
    NamedSource(
        name="toy_cylinder",
        mesh="toys/cylinder.obj",
        scale=1.0,
        why=("an elliptic cylinder (oval puck) from toys/, in metres: 5.8 x 7.7 x 11.5 cm"),
    ),
    NamedSource(
        name="toy_prism",
        mesh="toys/prism.obj",
        scale=1.0,
        why=("a rectangular frustum (tapered block) from toys/, in metres: 6.4 x 8.4 x 11.8 cm"),
    ),
    NamedSource(
        name="traffic_cone",
        mesh="racecar/meshes/cone.obj",
        scale=1.0,
        why=("a traffic cone on a square foot (racecar scenery, no URDF), in metres: 15 x 15 x 17 cm"),
    ),
)

#: Named candidates left out, with the reason.
EXCLUDED_NAMED: dict[str, str] = {
    "cube.obj": "a unit box: the primitive boxes cover boxes",
    "toys/cube.obj": "a box stored twice over (every face doubled): the primitive boxes cover boxes",
    "jenga/jenga.obj": "a unit box that jenga.urdf scales to 15 x 5 x 3 cm: the primitive boxes cover boxes",
    "domino/domino.obj": "a bevelled box 6.4 mm thick, below the 10 mm smallest extent",
    "stone.obj": "a 12-face slab (a box): the primitive boxes cover boxes",
    "sphere_smooth.obj": "a UV sphere: the primitive spheres cover spheres (textured_sphere_smooth.obj is the same)",
    "textured_sphere_smooth.obj": "the same sphere as sphere_smooth.obj",
    "torus/torus_textured.obj": "a plain torus: the primitive tori cover tori",
    "duck_vhacd.obj": "the duck's convex decomposition; the visual duck.obj is used",
    "lego/lego.obj": "34 overlapping open pieces; its decomposition lego_vhacd.obj is used",
    "objects/mug_col.obj": "the mug's collision proxy (102 open fragments); the visual mug is used",
    "urdf/mug.obj": "a copy of objects/mug.obj",
    "toys/concave_box.obj": "a flat 2 x 2 x 0.2 plate with a dimple: a plate, not an object to pick up",
    "toys/shape_sorter.obj": "a 40 cm hollow box with holes: a container; shrunk into range its walls are paper",
    "tray/*.obj": "1.2 m trays, flat and far beyond a hand",
    "table, plane, cloth, terrain, samurai_monastry, stadium, kiva_shelf": "scenery",
    "robot meshes (kuka_iiwa, franka_panda, xarm, husky, racecar, laikago, a1, aliengo, mini_cheetah, "
    "quadruped, bicycle, differential, gripper, l_finger*)": "robot links, not free objects",
}


def data_root() -> Path:
    """The installed ``pybullet_data`` folder; ImportError with the fix when pybullet is missing."""
    try:
        import pybullet_data
    except ImportError as e:  # the soft dependency: only the pybullet objects need it
        raise ImportError("the pybullet objects need the files that ship with pybullet: pip install pybullet") from e
    return Path(pybullet_data.getDataPath())


def urdf_mesh(urdf: Path) -> tuple[str, np.ndarray]:
    """(mesh file name, (3,) scale) of a URDF's first visual mesh; scale (1, 1, 1) when absent."""
    mesh = ET.parse(urdf).getroot().find("./link/visual/geometry/mesh")
    if mesh is None:
        raise InputError(f"{urdf} has no <visual><geometry><mesh>", "urdf")
    scale = np.array([float(s) for s in mesh.get("scale", "1 1 1").split()])
    if scale.shape != (3,):
        raise InputError(f"{urdf}: <mesh scale> must have three numbers, got {mesh.get('scale')!r}", "urdf")
    return mesh.get("filename"), scale


def random_paths(number: str, root: Path | None = None) -> tuple[Path, Path]:
    """(URDF, OBJ) of random blob NNN."""
    folder = (root or data_root()) / "random_urdfs" / number
    return folder / f"{number}.urdf", folder / f"{number}.obj"


def raw_vertices(obj: Path) -> np.ndarray:
    """(V, 3) float64 vertex positions of an OBJ file, in file units, without building a mesh."""
    rows = [line.split()[1:4] for line in obj.read_text().splitlines() if line.startswith("v ")]
    return np.array(rows, dtype=np.float64).reshape(-1, 3)


def obj_objects(obj: Path) -> list[tuple[np.ndarray, np.ndarray]]:
    """The ``o`` objects of an OBJ file, each as (vertices (V_i, 3) float64, faces (F_i, 3) int64).

    A convex decomposition stores one hull per ``o``; neighbouring hulls share vertex positions,
    so splitting a welded mesh by connectivity would fuse them: the file's own grouping is the
    truth. Polygons are fanned into triangles; texture and normal indices are ignored.
    """
    vertices: list[list[float]] = []
    groups: dict[str, list[list[int]]] = {}
    current = ""
    for line in obj.read_text().splitlines():
        tokens = line.split()
        if not tokens:
            continue
        if tokens[0] == "v":
            vertices.append([float(x) for x in tokens[1:4]])
        elif tokens[0] == "o":
            current = " ".join(tokens[1:])
        elif tokens[0] == "f":
            idx = [int(t.split("/")[0]) for t in tokens[1:]]
            idx = [i - 1 if i > 0 else len(vertices) + i for i in idx]  # 1-based, or relative when negative
            groups.setdefault(current, []).extend([idx[0], idx[k], idx[k + 1]] for k in range(1, len(idx) - 1))
    v = np.array(vertices, dtype=np.float64).reshape(-1, 3)
    out = []
    for faces in groups.values():
        f = np.array(faces, dtype=np.int64)
        used, local = np.unique(f, return_inverse=True)
        out.append((v[used], local.reshape(-1, 3)))
    return out


def scan_random_urdfs(
    root: Path | None = None, min_largest: float = 0.04, max_largest: float = 0.20, min_smallest: float = 0.01
) -> dict[str, str]:
    """Reasons to exclude random blobs, by number: non-finite vertices or extents out of range.

    Extents are those of the bounding box at the URDF scale, in metres (the outer surface of the
    union has the same bounding box). Reads only the files: about 3 s for all 1000.
    """
    out = {}
    for i in range(RANDOM_COUNT):
        number = f"{i:03d}"
        urdf, obj = random_paths(number, root)
        _, scale = urdf_mesh(urdf)
        v = raw_vertices(obj)
        if not np.isfinite(v).all():
            out[number] = "its OBJ has NaN vertex coordinates"
            continue
        ext = np.sort(np.ptp(v * scale, axis=0))
        if ext[0] < min_smallest or ext[2] < min_largest or ext[2] > max_largest:
            out[number] = "extents %.1f x %.1f x %.1f mm out of range" % tuple(1000 * ext)
    return out
