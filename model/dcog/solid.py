"""A shape fitted to a camera's view (:mod:`model.geometry.primitive_fit`) as a solid the hand
keeps out of.

The occupied slab of :class:`model.dcog.occlusion.OcclusionGrid` covers only what lies behind the
seen silhouette. Fingers that wrap round an object reach past it, where a sensor saw the surface at
a grazing angle or not at all, and that is where most of the hand vertices that end up inside
the real object lie. Where a sphere, cylinder or box explains the view, the object's whole extent
is known, silhouette or not: E_scene (:mod:`model.dcog.scene`) then also pushes out every vertex
more than SURFACE_TOLERANCE_M inside it.

Frames and units: DCoG's internal frame, metres.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import Tensor

from ..geometry.primitive_fit import Box, Cylinder, Primitive, Sphere
from .occlusion import SURFACE_TOLERANCE_M


@dataclass(frozen=True)
class SolidTerm:
    """kind: 'sphere', 'cylinder' or 'box'; centre: (3,); axes: (3, 3) the box's axes as rows, or
    (1, 3) the cylinder's axis, or (0, 3); size: (3,) the box's half extents, (2,) the cylinder's
    radius and half length, or (1,) the sphere's radius."""

    kind: str
    centre: Tensor
    axes: Tensor
    size: Tensor

    @classmethod
    def of(cls, shape: Primitive, dtype=torch.float32, device="cpu") -> SolidTerm:
        def t(a):
            return torch.as_tensor(a, dtype=dtype, device=device)

        if isinstance(shape, Sphere):
            return cls("sphere", t(shape.centre), t([[0.0] * 3])[:0], t([shape.radius]))
        if isinstance(shape, Cylinder):
            return cls("cylinder", t(shape.centre), t(shape.axis[None]), t([shape.radius, shape.half_length]))
        if isinstance(shape, Box):
            return cls("box", t(shape.centre), t(shape.rotation), t(shape.half))
        raise TypeError(f"not a fitted shape: {shape!r}")

    def signed_distance(self, v: Tensor) -> Tensor:
        """v: (B, V, 3) -> (B, V) signed distance to the surface, negative inside, metres."""
        r = v - self.centre
        if self.kind == "sphere":
            return r.norm(dim=-1) - self.size[0]
        if self.kind == "cylinder":
            h = r @ self.axes[0]
            rho = (r - h[..., None] * self.axes[0]).norm(dim=-1)
            q = torch.stack([rho - self.size[0], h.abs() - self.size[1]], dim=-1)
        else:
            q = (r @ self.axes.T).abs() - self.size
        return q.clamp_min(0).norm(dim=-1) + q.max(-1).values.clamp_max(0)

    def depth(self, v: Tensor) -> Tensor:
        """v: (B, V, 3) -> (B, V) how far each point lies inside the solid beyond
        SURFACE_TOLERANCE_M (a fingertip touching it is E_pen's business), metres; 0 elsewhere."""
        return torch.relu(-self.signed_distance(v) - SURFACE_TOLERANCE_M)
