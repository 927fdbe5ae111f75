"""Success and force closure against the opening, per probe run (release_v1/openings.png).

python bench/results/release_v1/plot_openings.py
"""

from __future__ import annotations

import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

HERE = Path(__file__).resolve().parent
#: (folder, row, label): the uniform openings ("as made" is 0) of each probe run.
RUNS = (
    ("val_seed0", "partial view + camera", "validation views, camera, seed 0"),
    ("val_seed1", "partial view + camera", "validation views, camera, seed 1"),
    ("val_seed1", "complete", "validation, whole cloud, seed 1"),
    ("dev_whole_seed0", "complete", "development shapes, whole cloud, seed 0"),
)


def _alpha(opening: str) -> float | None:
    if opening == "as made":
        return 0.0
    kind, _, a = opening.partition(" ")
    return float(a) if kind == "all" else None


def main() -> None:
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2), sharex=True)
    for folder, row, label in RUNS:
        rows = [r for r in json.loads((HERE / folder / "rows.json").read_text()) if r["row"] == row]
        alphas = sorted({a for r in rows if (a := _alpha(r["opening"])) is not None})
        for ax, key in zip(axes, ("success", "force_closure"), strict=True):
            rates = []
            for a in alphas:
                at = [r[key] for r in rows if _alpha(r["opening"]) == a]
                rates.append(100 * sum(at) / len(at))
            ax.plot(alphas, rates, marker="o", label=label)
    for ax, title in zip(axes, ("protocol success %", "force closure %"), strict=True):
        ax.set_title(title)
        ax.set_xlabel("opening α (share of each finger joint's bend given back; < 0 closes)")
        ax.axvline(0, color="grey", lw=0.8)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8)
    fig.suptitle("release_v1: one DCoG run per case, its answer scored opened by α (same runs at every α)")
    fig.tight_layout()
    fig.savefig(HERE / "openings.png", dpi=110)


if __name__ == "__main__":
    main()
