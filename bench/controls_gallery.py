"""Pictures of the caller's controls, for docs/: a mug held by its handle (a contact region), a knife
held away from its blade (an avoid region), the left and the right hand on one object, and four
distinct grasps of one object.

    python bench/controls_gallery.py --out docs

The mug and the knife are built here from primitives (the object sets hold neither); the other
two use a test-split object. Shipped weights, seed 0, DCoG's defaults; each picture's title gives
the figures the result reports.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
import trimesh

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

REGION = {"contact": (0.17, 0.64, 0.37), "avoid": (0.84, 0.19, 0.12), "object": (0.6, 0.6, 0.6)}
HANDS = [(0.93, 0.72, 0.56), (0.56, 0.72, 0.93), (0.70, 0.90, 0.60), (0.95, 0.85, 0.45)]


def mug() -> trimesh.Trimesh:
    """A 8 cm wide, 9.5 cm tall mug body with a ring handle on its +x side, metres."""
    body = trimesh.creation.cylinder(radius=0.04, height=0.095, sections=48)
    handle = trimesh.creation.torus(major_radius=0.026, minor_radius=0.007, major_sections=48, minor_sections=16)
    handle.apply_transform(trimesh.transformations.rotation_matrix(np.pi / 2, [1, 0, 0]))
    handle.apply_translation([0.052, 0.0, 0.0])
    return trimesh.util.concatenate([body, handle])


def knife() -> trimesh.Trimesh:
    """A 10 cm handle (x < 0) and a 13 cm blade 2 mm thin (x > 0), metres."""
    handle = trimesh.creation.box((0.10, 0.024, 0.018))
    handle.apply_translation([-0.05, 0.0, 0.0])
    blade = trimesh.creation.box((0.13, 0.028, 0.002))
    blade.apply_translation([0.065, 0.002, 0.0])
    return trimesh.util.concatenate([handle, blade])


def draw(path: Path, panels: list[dict], title: str) -> Path:
    """panels: {"points", "colors", "hands": [(vertices, faces, rgb)], "label", "view": (elev, azim)}."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    from model.geometry.mesh import face_normals
    from model.hand.render import frame_axes

    fig = plt.figure(figsize=(5.2 * len(panels), 5.2))
    for i, p in enumerate(panels):
        ax = fig.add_subplot(1, len(panels), i + 1, projection="3d")
        elev, azim = p.get("view", (20, -60))
        e, a = np.deg2rad(elev), np.deg2rad(azim)
        eye = np.array([np.cos(e) * np.cos(a), np.cos(e) * np.sin(a), np.sin(e)])
        everything = [p["points"]]
        for v, f, rgb in p["hands"]:
            tri = v[f]
            shade = 0.35 + 0.65 * np.clip(np.abs(face_normals(v, f) @ eye), 0, 1)
            coll = Poly3DCollection(tri, facecolors=np.clip(np.asarray(rgb) * shade[:, None], 0, 1), edgecolors="none")
            coll.set_alpha(0.85)
            ax.add_collection3d(coll)
            everything.append(v)
        ax.scatter(*p["points"].T, s=1.5, c=p["colors"], depthshade=False)
        frame_axes(ax, np.concatenate(everything), elev, azim)
        ax.set_title(p["label"], fontsize=10)
    fig.suptitle(title, fontsize=11)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def colours(n: int, masks: dict[str, np.ndarray]) -> np.ndarray:
    c = np.tile(REGION["object"], (n, 1))
    for name, m in masks.items():
        c[m] = REGION[name]
    return c


def main() -> int:
    import torch

    from model.benchmark import BenchmarkCase, BenchmarkConfig, case_object
    from model.benchmark_cases import load_case_list
    from model.cloud_options import CloudOptions
    from model.contact.regions import PointRegion
    from model.dcog.config import DCoGConfig
    from model.hand.asset import load_hand_asset
    from model.pipeline import GraspPipeline

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="docs")
    args = ap.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    torch.set_num_threads(2)
    pipe = GraspPipeline.from_weights(load_hand_asset("builtin"))
    rf, lf = pipe.asset.faces, pipe.left_asset.faces
    cfg = DCoGConfig(seed=0)

    # A mug by its handle.
    pts = np.asarray(trimesh.sample.sample_surface(mug(), 3000, seed=0)[0])
    handle = PointRegion.of({"box": {"min": [0.041, -0.05, -0.05], "max": [0.1, 0.05, 0.05]}}, "contact_region")
    free = pipe.grasp(pts, config=cfg)
    held = pipe.grasp(pts, config=cfg, cloud=CloudOptions(contact_region=handle))
    m = handle.select(pts)
    draw(
        out / "controls_mug_handle.png",
        [
            {"points": pts, "colors": colours(len(pts), {}), "hands": [(free.vertices, rf, HANDS[0])],
             "label": "no region", "view": (25, -35)},
            {"points": pts, "colors": colours(len(pts), {"contact": m}), "hands": [(held.vertices, rf, HANDS[0])],
             "label": "contact_region: a box round the handle (green)", "view": (25, -35)},
        ],
        "A mug held by its handle",
    )  # fmt: skip

    # A knife away from its blade.
    pts = np.asarray(trimesh.sample.sample_surface(knife(), 3000, seed=0)[0])
    blade = PointRegion.of({"box": {"min": [0.0, -1, -1], "max": [1, 1, 1]}}, "avoid_region")
    free = pipe.grasp(pts, config=cfg)
    held = pipe.grasp(pts, config=cfg, cloud=CloudOptions(avoid_region=blade))
    m = blade.select(pts)
    mm = held.best.candidate.avoid_clearance * 1e3
    draw(
        out / "controls_knife.png",
        [
            {"points": pts, "colors": colours(len(pts), {}), "hands": [(free.vertices, rf, HANDS[0])],
             "label": "no region", "view": (35, -70)},
            {"points": pts, "colors": colours(len(pts), {"avoid": m}), "hands": [(held.vertices, rf, HANDS[0])],
             "label": f"avoid_region: the blade (red); the hand keeps {mm:.0f} mm off it", "view": (35, -70)},
        ],
        "A knife held away from its blade",
    )  # fmt: skip

    # Left and right on one test-split object; four grasps of another.
    cases = dict(load_case_list())
    oid = "prim/cylinder_d053_h150mm"
    _, pts = case_object(BenchmarkCase(oid, cases[oid]), BenchmarkConfig())
    right = pipe.grasp(pts, config=cfg)
    left = pipe.grasp(pts, config=cfg, hand="left")
    draw(
        out / "controls_left_right.png",
        [
            {"points": pts, "colors": colours(len(pts), {}), "hands": [(right.vertices, rf, HANDS[0])],
             "label": "hand: right"},
            {"points": pts, "colors": colours(len(pts), {}), "hands": [(left.vertices, lf, HANDS[1])],
             "label": "hand: left (MANO's left-hand convention)"},
        ],
        f"Left and right hands on {oid}",
    )  # fmt: skip
    oid = "prim/box_090x054x036mm"
    _, pts = case_object(BenchmarkCase(oid, cases[oid]), BenchmarkConfig())
    g = pipe.grasp(pts, config=cfg, n_samples=4, n_grasps=4)
    panels = []
    for k, c in enumerate(g.grasps):
        p = "" if c.hold_probability is None else f", p(holds) {c.hold_probability:.2f}"
        panels.append(
            {"points": pts, "colors": colours(len(pts), {}), "hands": [(c.vertices, rf, HANDS[k % 4])],
             "label": f"grasp {k + 1}{p}"}
        )  # fmt: skip
    spread = g.diversity["tip_spread"] * 100 if g.diversity else 0.0
    draw(out / "controls_k4.png", panels, f"n_grasps 4 on {oid}: tip spread {spread:.1f} cm")
    print(f"wrote {out}/controls_*.png")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
