"""Hand models in MANO's format and the differentiable layer over them.

The public API: load a hand (:func:`load_hand_asset`: "builtin", a ``MANO_RIGHT.pkl`` or an
``.npz``; :func:`asset_from_arrays`), pose it (:class:`HandLayer`, metres), and find its contact
regions (:func:`hand_regions`). The skeleton's names and order are in :mod:`.topology`.
Everything else in the package is the machinery behind these.
"""

from .asset import BUILTIN_NAME, HandAsset, asset_from_arrays, load_hand_asset
from .layer import HandLayer, HandOutput
from .regions import HandRegions, hand_regions
from .topology import FINGER_JOINTS, FINGERS, JOINT_NAMES, MANO_PARENTS, MANO_TIP_VERTEX_IDS

__all__ = [
    "BUILTIN_NAME",
    "FINGERS",
    "FINGER_JOINTS",
    "JOINT_NAMES",
    "MANO_PARENTS",
    "MANO_TIP_VERTEX_IDS",
    "HandAsset",
    "HandLayer",
    "HandOutput",
    "HandRegions",
    "asset_from_arrays",
    "hand_regions",
    "load_hand_asset",
]
