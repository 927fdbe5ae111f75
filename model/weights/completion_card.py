"""The card of the shipped back-depth network (``completion.pt``), written from the run that made it.

Everything in it is read from files the commands wrote: the views folder's ``completion_card.json``,
the training run's ``summary.json`` and ``log.jsonl``. It sits beside MODEL_CARD.md (which the
CVAE and classifier publish writes) as COMPLETION_CARD.md.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path

from ..completion.dataset import CARD_NAME
from ..errors import InputError
from ..io.weights import read_blob, save_blob
from . import SHIPPED, WEIGHTS_DIR
from .card import read_json

CARD_FILE = "COMPLETION_CARD.md"


def completion_commands(data: Sequence[dict], summary: dict, turns: int = 1) -> list[str]:
    """The command lines that remake the views and the training from their own settings."""
    names = ["VIEWS"] if len(data) == 1 else [f"VIEWS_{i + 1}" for i in range(len(data))]
    lines = [
        f"graingrasp train completion-views --out {n} --views-per-object {d['config']['views_per_object']} "
        f"--seed {d['config']['seed']} --workers 2"
        for n, d in zip(names, data, strict=True)
    ]
    c = summary["config"]
    lines.append(
        f"graingrasp train completion --data {' '.join(names)} --out runs/completion --epochs {c['epochs']} "
        f"--batch-size {c['batch_size']} --lr {c['lr']} --seed {c['seed']}"
        + (f" --quantile {c['quantile']}" if c.get("quantile", 0.5) != 0.5 else "")
        + (f" --local-k {k}" if (k := summary["network"].get("local_k", 0)) else "")
    )
    lines.append(
        f"graingrasp train publish-completion --views {' '.join(names)} --run runs/completion"
        + (f" --turns {turns}" if turns > 1 else "")
    )
    return lines


def _loss_words(q: float) -> str:
    if q == 0.5:
        return "L1"
    return f"the pinball loss at quantile {q:g} (a too-shallow back costs {q / (1 - q):.2f}x a too-deep one)"


def completion_card(views: Sequence[Path], run: Path, notes: Sequence[str] = (), turns: int = 1) -> str:
    data = [read_json(Path(v) / CARD_NAME) for v in views]
    summary = read_json(run / "summary.json")
    best = summary["best"]
    log = [json.loads(x) for x in (run / "log.jsonl").read_text().splitlines() if x.strip()]
    cfg = data[0]["config"]
    lines = [
        "# Model card: the back-depth network (`completion.pt`)",
        "",
        "It guesses how deep an object runs behind each point a single depth camera saw of it, along",
        "the camera's ray: the unseen back that DCoG keeps the hand out of and the CVAE and classifier",
        "read, for clouds that come with a camera position. Without it the service falls back to the",
        "rim-sphere guess (model.dcog.occlusion.back_depths), which is also one of its inputs.",
        "",
        f"- Network: a PointNet over the view's points (model.completion.network, "
        f"{summary['parameters']:,} parameters): per-point features, "
        + (
            f"an edge layer over each point's {k} nearest points, "
            if (k := summary["network"].get("local_k", 0))
            else ""
        )
        + "their max over the view, a per-point head; it answers a correction to the rim-sphere thickness.",
        f"- Data: {sum(d['views'] for d in data):,} views of the {data[0]['objects']} training-split objects "
        f"(pybullet_data and trimesh primitives; no test object), {cfg['views_per_object']} per object, each "
        "posed and seen as a data-engine attempt is (random scale and pose, a random camera 3-6 bounding radii "
        "away, half the views with 1-2 mm of depth noise and 3 % strays, statistical outliers dropped), "
        f"{cfg['keep']} of its points kept; the truth ray-cast on the mesh (where each ray leaves it).",
        f"- Training: {_loss_words(summary['config'].get('quantile', 0.5))} on the thickness in units of the "
        "view's RMS radius, views turned about the camera "
        f"axis and mirrored; {summary['train_views']} training and {summary['val_views']} validation views "
        "(the shared object split, model.data.splits).",
        f"- Kept: epoch {best['epoch']} of {summary['config']['epochs']}, the lowest validation loss; its error "
        f"{best['val_error']:.3f} against the rim-sphere guess's {best['val_guess_error']:.3f} "
        f"(mean |error|, RMS radii; {100 * (1 - best['val_error'] / best['val_guess_error']):.0f} % less); "
        f"training took {log[-1]['seconds'] / 60:.0f} min.",
        *(
            [f"- Read: each view {turns} times, turned about the camera axis (every other read mirrored), averaged."]
            if turns > 1
            else []
        ),
        "",
        "Made by:",
        "",
        "```sh",
        *completion_commands(data, summary, turns),
        "```",
    ]
    if notes:
        lines += ["", "Notes:", "", *[f"- {n}" for n in notes]]
    return "\n".join(lines) + "\n"


def publish_completion(
    views: Sequence[Path], run: Path, dest: Path = WEIGHTS_DIR, notes: Sequence[str] = (), turns: int = 1
) -> Path:
    """Copy the run's best weights into ``dest`` as completion.pt, set to average ``turns`` turned
    reads of a view, and write COMPLETION_CARD.md there."""
    if not (run / "best.pt").is_file():
        raise InputError(f"{run} holds no best.pt: is it a finished `graingrasp train completion` run?", "run")
    if turns < 1:
        raise InputError(f"turns is {turns}: a view is read at least once", "turns")
    card = completion_card(views, run, notes, turns)
    _write_weights(run / "best.pt", dest, turns)
    (dest / CARD_FILE).write_text(card)
    return dest / CARD_FILE


def _write_weights(src: Path, dest: Path, turns: int) -> None:
    """Copy the completion file ``src`` into ``dest`` as completion.pt, set to read a view
    ``turns`` times."""
    blob = read_blob(src, "completion network")
    kept = {k: v for k, v in blob.items() if k not in ("format", "config", "state_dict")}
    dest.mkdir(parents=True, exist_ok=True)
    save_blob(
        dest / SHIPPED["completion"], blob["format"], blob["config"], blob["state_dict"], {**kept, "turns": turns}
    )
