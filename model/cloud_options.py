"""What a caller says about a cloud beyond its points: the scene it sits in, the regions fingers
may touch or must keep off, and whether statistical outliers are left out.

:class:`CloudOptions` is one typed value that :meth:`model.pipeline.GraspPipeline.contact_maps`,
:meth:`~model.pipeline.GraspPipeline.run` and :meth:`~model.pipeline.GraspPipeline.grasp` read
alike. Everything in it is in the cloud's frame and units.
"""

from __future__ import annotations

from dataclasses import dataclass

from .contact.regions import PointRegion
from .dcog.scene import Scene


@dataclass(frozen=True)
class CloudOptions:
    """scene: a support plane and the camera the cloud was seen from (:class:`~model.dcog.scene.
    Scene`), or None for a cloud of the whole surface in free space; contact_region: fingertips
    get points inside it only; avoid_region: no fingertip inside it, and every hand vertex keeps
    :data:`~model.contact.regions.AVOID_CLEARANCE_M` from its points (:mod:`model.contact.regions`);
    remove_outliers: leave statistical outliers out (:mod:`model.geometry.outliers`; default True,
    because a stray point far from the object pulls contacts and E_pen off it)."""

    scene: Scene | None = None
    contact_region: PointRegion | None = None
    avoid_region: PointRegion | None = None
    remove_outliers: bool = True

    def mirrored(self) -> CloudOptions:
        """The options of the cloud mirrored through x = 0 (:mod:`model.hand.mirror`): a mask keeps
        its points, which mirroring keeps in order; boxes, spheres, planes and cameras move."""
        return CloudOptions(
            None if self.scene is None else self.scene.mirrored(),
            None if self.contact_region is None else self.contact_region.mirrored(),
            None if self.avoid_region is None else self.avoid_region.mirrored(),
            self.remove_outliers,
        )
