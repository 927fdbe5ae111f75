"""The primitive objects: boxes, cylinders, spheres, capsules, cones and tori at graspable sizes.

Sizes come from fixed rules (no randomness), in whole millimetres, each kind spanning the
graspable range (``model.objects.size``): the largest extent from 4 to 20 cm, none thinner than
1 cm. Cubes stop at 10 cm and spheres at 15 cm, beyond which a hand no longer spans them. Axes of
revolution are along z.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: Sides of the round primitives: facets under 0.25 mm deep on a 20 cm cone, tube or ring.
ROUND_SECTIONS = 48


def _mm(x: float) -> int:
    """Round half up to a whole millimetre, at least 10 (the smallest graspable thickness)."""
    return max(10, int(np.floor(x + 0.5)))


@dataclass(frozen=True)
class Primitive:
    """A primitive shape; dims in millimetres, meaning per kind:

    box (x, y, z) sorted descending; cylinder, cone (diameter, height); sphere (diameter,);
    capsule (diameter, total length); torus (outer diameter, tube diameter).
    """

    kind: str
    dims: tuple[int, ...]

    @property
    def object_id(self) -> str:
        d = self.dims
        if self.kind == "box":
            return "prim/box_%03dx%03dx%03dmm" % d
        if self.kind in ("cylinder", "cone"):
            return f"prim/{self.kind}_d{d[0]:03d}_h{d[1]:03d}mm"
        if self.kind == "sphere":
            return f"prim/sphere_d{d[0]:03d}mm"
        if self.kind == "capsule":
            return f"prim/capsule_d{d[0]:03d}_l{d[1]:03d}mm"
        return f"prim/torus_d{d[0]:03d}_t{d[1]:03d}mm"

    @property
    def extents(self) -> np.ndarray:
        """(3,) bounding-box extents in metres."""
        d = np.asarray(self.dims, dtype=np.float64) / 1000
        if self.kind == "box":
            return d
        if self.kind == "sphere":
            return np.repeat(d[0], 3)
        if self.kind == "torus":
            return np.array([d[0], d[0], d[1]])
        return np.array([d[0], d[0], d[1]])  # cylinder, cone, capsule: diameter, diameter, length

    def mesh(self):
        """The closed, outward-oriented trimesh.Trimesh in metres (not yet centred or refined)."""
        import trimesh

        d = np.asarray(self.dims, dtype=np.float64) / 1000
        c = trimesh.creation
        if self.kind == "box":
            return c.box(extents=d)
        if self.kind == "cylinder":
            return c.cylinder(radius=d[0] / 2, height=d[1], sections=ROUND_SECTIONS)
        if self.kind == "cone":
            return c.cone(radius=d[0] / 2, height=d[1], sections=ROUND_SECTIONS)
        if self.kind == "sphere":
            return c.icosphere(subdivisions=3, radius=d[0] / 2)
        if self.kind == "capsule":
            return c.capsule(height=d[1] - d[0], radius=d[0] / 2, count=[ROUND_SECTIONS, ROUND_SECTIONS // 2])
        return c.torus(
            major_radius=(d[0] - d[1]) / 2,
            minor_radius=d[1] / 2,
            major_sections=ROUND_SECTIONS,
            minor_sections=ROUND_SECTIONS // 2,
        )


def primitive_family() -> tuple[Primitive, ...]:
    """All primitives, in a fixed order: 24 boxes, 18 cylinders, 12 each of the other kinds."""
    out: list[Primitive] = []
    # Boxes: cubes, bricks (1 : 0.6 : 0.4), square bars (1 : 0.3 : 0.3) and slabs (1 : 0.5 : 0.15).
    for a in (40, 50, 60, 70, 85, 100):
        out.append(Primitive("box", (a, a, a)))
    for ratio in ((0.6, 0.4), (0.3, 0.3), (0.5, 0.15)):
        for a in (60, 90, 120, 150, 180, 200):
            out.append(Primitive("box", (a, _mm(ratio[0] * a), _mm(ratio[1] * a))))
    # Cylinders: bottles (d = 0.35 h), tins (d = 0.7 h), discs (h = 0.3 d).
    for h in (60, 90, 120, 150, 180, 200):
        out.append(Primitive("cylinder", (_mm(0.35 * h), h)))
    for h in (40, 60, 80, 100, 120, 140):
        out.append(Primitive("cylinder", (_mm(0.7 * h), h)))
    for d in (40, 60, 80, 100, 120, 140):
        out.append(Primitive("cylinder", (d, _mm(0.3 * d))))
    for d in range(40, 151, 10):
        out.append(Primitive("sphere", (d,)))
    # Capsules: thin (d = 0.25 l) and stout (d = 0.45 l).
    for ratio in (0.25, 0.45):
        for length in (50, 80, 110, 140, 170, 200):
            out.append(Primitive("capsule", (_mm(ratio * length), length)))
    # Cones: pointed (d = 0.6 h) and wide (h = 0.5 d).
    for h in (40, 60, 90, 120, 160, 200):
        out.append(Primitive("cone", (_mm(0.6 * h), h)))
    for d in (40, 60, 90, 120, 160, 200):
        out.append(Primitive("cone", (d, _mm(0.5 * d))))
    # Tori: rings (tube = 0.2 D) and doughnuts (tube = 0.33 D).
    for ratio in (0.2, 0.33):
        for outer in (50, 70, 90, 120, 150, 200):
            out.append(Primitive("torus", (outer, _mm(ratio * outer))))
    return tuple(out)
