"""Pictures of what the learned parts do: CVAE contact maps and grasps, beside the geometric proposer's.

For the first ``--cases`` of the committed benchmark list (model/benchmark_cases.json, so no
method's success chose them): ``maps.png``, one row per object with ``--samples`` CVAE draws (every
finger coloured: thumb red, index green, middle blue, ring yellow, pinky magenta) and the geometric
proposer's map last; ``grasps.png``, per object the pipeline's grasp from the first CVAE draw
("complete") next to the grasp from the geometric map, each titled with the protocol's verdict and
the six-direction hold count.

python bench/gallery.py [--cases 6] [--samples 4] [--cvae W] [--classifier W] [--out docs/gallery]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
from case_runs import add_case_options, pipeline_and_cases
from tqdm import tqdm

from model.benchmark import BenchmarkConfig, case_object
from model.contact.proposer import propose_contacts
from model.contact.render import render_contact_maps
from model.dcog.config import DCoGConfig
from model.evaluation.config import EvaluationConfig
from model.evaluation.metrics import evaluate_grasp
from model.geometry.mesh import face_normals
from model.hand.render import SKIN

OBJECT_COLOR = (0.45, 0.6, 0.9)


def _panel(ax, hand: np.ndarray, hand_faces: np.ndarray, mesh, title: str) -> None:
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    for v, f, c in ((mesh.vertices, mesh.faces, OBJECT_COLOR), (hand, hand_faces, SKIN)):
        tri = v[f]
        n = face_normals(v, f)
        shade = 0.45 + 0.55 * np.abs(n @ np.array([0.3, -0.5, 0.8]) / np.linalg.norm([0.3, -0.5, 0.8]))
        ax.add_collection3d(Poly3DCollection(tri, facecolors=np.asarray(c)[None] * shade[:, None], linewidths=0))
    allv = np.concatenate([hand, mesh.vertices])
    lo, hi = allv.min(0), allv.max(0)
    mid, half = (lo + hi) / 2, (hi - lo).max() / 2
    for setter, m in zip((ax.set_xlim, ax.set_ylim, ax.set_zlim), mid, strict=True):
        setter(m - half, m + half)
    ax.view_init(25, -60)
    ax.set_axis_off()
    ax.set_title(title, fontsize=8)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    add_case_options(ap, cases=6, out="docs/gallery")
    args = ap.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    pipe, cases = pipeline_and_cases(args)
    asset = pipe.asset
    bcfg = BenchmarkConfig(cvae_weights=None, classifier_weights=None, variants=("geometric maps",))  # cases only
    ecfg = EvaluationConfig(hold_test=True)
    map_rows, grasp_rows = [], []
    for case in tqdm(cases, desc="cases", unit="case"):
        mesh, pts = case_object(case, bcfg)
        maps = pipe.contact_maps(pts, n_samples=args.samples, seed=0).labels
        geo = propose_contacts(pts - pts.mean(0), seed=0)
        map_rows.append((pts, np.concatenate([maps, geo[None]]), case.object_id))
        row = []
        for name, labels in (("complete", maps[0]), ("geometric", geo)):
            res = pipe.run(pts, config=DCoGConfig(iterations=args.iterations, seed=0), contact_map=labels)
            m = evaluate_grasp(res.best.vertices, asset.faces, mesh.vertices, mesh.faces, config=ecfg)
            verdict = "success" if m.success else "failure"
            row.append((res.best.vertices, f"{name}: {verdict}, holds {m.hold_directions}/6, ε {m.epsilon:.3f}"))
        grasp_rows.append((mesh, case.object_id, row))
    titles = [f"CVAE draw {i + 1}" for i in range(args.samples)] + ["geometric proposer"]
    render_contact_maps(out / "maps.png", map_rows, titles)

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig = plt.figure(figsize=(7, 3.3 * len(grasp_rows)))
    for r, (mesh, oid, row) in enumerate(grasp_rows):
        for i, (hand, title) in enumerate(row):
            ax = fig.add_subplot(len(grasp_rows), 2, 2 * r + i + 1, projection="3d")
            _panel(ax, hand, asset.faces, mesh, f"{oid}\n{title}")
    fig.tight_layout()
    fig.savefig(out / "grasps.png", dpi=90)
    plt.close(fig)
    print(f"wrote {out / 'maps.png'} and {out / 'grasps.png'}")


if __name__ == "__main__":
    main()
