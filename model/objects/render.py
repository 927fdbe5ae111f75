"""A contact sheet of catalogue objects (matplotlib, headless): a person checks they look graspable.

``python -m model.objects sheet [PATH]`` writes the sheet of 24 test objects (spread over the
sources) to ``docs/objects_test_split.png``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..geometry.mesh import face_normals

COLOURS = {"pybullet_random": (0.55, 0.70, 0.90), "pybullet_named": (0.95, 0.65, 0.35), "primitive": (0.60, 0.85, 0.60)}
#: Faces drawn per object at most; a bigger mesh draws a uniform subset (holes show in the picture).
MAX_FACES = 60000


def sheet_ids(count: int = 24) -> list[str]:
    """count test ids spread over the sources: every named one, one per primitive kind, the rest blobs."""
    from .catalogue import get_spec
    from .split import object_ids

    test = object_ids("test")
    named = [i for i in test if get_spec(i).source == "pybullet_named"]
    kinds: dict[str, str] = {}
    for i in test:
        p = get_spec(i).primitive
        if p is not None:
            kinds.setdefault(p.kind, i)
    chosen = named + list(kinds.values())
    blobs = [i for i in test if get_spec(i).source == "pybullet_random"]
    chosen += blobs[: max(0, count - len(chosen))]
    return chosen[:count]


def render_contact_sheet(object_ids: list[str], path: str | Path, columns: int = 6) -> Path:
    """Render each object (loaded with ``load_object``) in its own panel, titled with its id and its
    bounding-box extents in mm, into one PNG at path. The view is the same for all, scaled per panel
    (the sizes are in the titles)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    from .catalogue import get_spec
    from .load import load_object

    rows = -(-len(object_ids) // columns)
    fig = plt.figure(figsize=(3.0 * columns, 3.2 * rows))
    light = np.array([0.4, -0.5, 0.75])
    light /= np.linalg.norm(light)
    for k, oid in enumerate(object_ids):
        spec = get_spec(oid)
        mesh = load_object(oid)
        faces = np.asarray(mesh.faces)
        if len(faces) > MAX_FACES:
            faces = faces[np.linspace(0, len(faces) - 1, MAX_FACES).astype(int)]
        tri = np.asarray(mesh.vertices)[faces]
        normal = face_normals(mesh.vertices, faces)
        shade = 0.35 + 0.65 * np.clip(normal @ light, 0, 1)
        colour = np.clip(np.asarray(COLOURS[spec.source]) * shade[:, None], 0, 1)
        ax = fig.add_subplot(rows, columns, k + 1, projection="3d")
        ax.add_collection3d(Poly3DCollection(tri, facecolors=colour, edgecolors="none"))
        half = float(mesh.extents.max()) / 2
        for setter in (ax.set_xlim, ax.set_ylim, ax.set_zlim):
            setter(-half, half)
        ax.set_box_aspect((1, 1, 1))
        ax.view_init(25, -60)
        ax.set_axis_off()
        ext = " x ".join(f"{1000 * e:.0f}" for e in np.sort(mesh.extents)[::-1])
        flags = "" if spec.watertight else (" (closed)" if spec.closed else " (open)")
        ax.set_title(f"{oid}\n{ext} mm{flags}", fontsize=8)
    fig.tight_layout()
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=90)
    plt.close(fig)
    return out
