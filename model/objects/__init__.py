"""Graspable objects that need no download: a catalogue, a fixed held-out split, sampling.

Sources (see ``pybullet_source.py``, ``primitives.py`` and ``real_source.py``): pybullet's 1000
random blobs (975 kept), nine named pybullet_data objects and 90 trimesh primitives, all in metres
at sizes one hand grasps (``size.py``); and 75 real household meshes at their real size, read from
a folder the project does not ship (``$GRAINGRASP_REAL_OBJECTS``, default ``../shared/objects``).
``load_object(id)`` builds a cleaned mesh centred at its bounding-box centre;
``object_ids("train" | "test" | "all", group)`` reads the committed splits (``split.json`` for the
built-in sources, ``real_objects.json`` for the real ones; group "builtin", "real" or "everything").
"""

from .catalogue import ObjectSpec, catalogue, get_spec
from .load import load_object
from .primitives import Primitive
from .sampling import Pose, SurfaceSample, random_pose, random_rotation, random_scale, sample_surface
from .size import GRASPABLE, GraspableRange
from .split import object_ids

__all__ = [
    "GRASPABLE",
    "GraspableRange",
    "ObjectSpec",
    "Pose",
    "Primitive",
    "SurfaceSample",
    "catalogue",
    "get_spec",
    "load_object",
    "object_ids",
    "random_pose",
    "random_rotation",
    "random_scale",
    "sample_surface",
]
