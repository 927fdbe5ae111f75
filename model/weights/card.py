"""The model card of the shipped weights, written from the runs that produced them.

Everything in it is read from files the commands wrote: the data card of the data-engine run,
each training run's ``config.json`` and ``metrics.jsonl``, and the weights' own metadata.
"""

from __future__ import annotations

import json
import shutil
from collections.abc import Sequence
from pathlib import Path

import torch

from ..errors import InputError
from . import SHIPPED, WEIGHTS_DIR

CLASSES = ("none", "thumb", "index", "middle", "ring", "pinky")


def read_json(path: Path) -> dict:
    if not path.is_file():
        raise InputError(f"{path} is missing: is this a finished run directory?", "run")
    return json.loads(path.read_text())


def _metrics(run: Path) -> list[dict]:
    p = run / "metrics.jsonl"
    if not p.is_file():
        raise InputError(f"{p} is missing: is this a finished run directory?", "run")
    return [json.loads(x) for x in p.read_text().splitlines() if x.strip()]


def _params(path: Path) -> int:
    blob = torch.load(path, map_location="cpu", weights_only=True)
    return int(sum(v.numel() for k, v in blob["state_dict"].items() if not k.endswith("num_batches_tracked")))


def _kept_epoch(weights: Path, metrics: list[dict]) -> dict:
    epoch = torch.load(weights, map_location="cpu", weights_only=True).get("epoch")
    return next((m for m in metrics if m["epoch"] == epoch), metrics[-1])


def _score_table(val: dict, n: int) -> list[str]:
    keys = [("prior", "prior sample"), (f"best_of_{n}", f"best of {n} samples"), ("reconstruction", "reconstruction")]
    lines = ["| class | " + " | ".join(f"{label} Dice / IoU" for _, label in keys) + " |", "|---|" + "---|" * len(keys)]
    for c in CLASSES:
        cells = [f"{val[k][c]['dice']:.3f} / {val[k][c]['iou']:.3f}" for k, _ in keys]
        lines.append(f"| {c} | " + " | ".join(cells) + " |")
    return lines


def _hold_lines(m: dict) -> list[str]:
    """The hold head's validation figures (nothing for a classifier without it)."""
    if "val_hold_auc" not in m:
        return []
    return [
        f"Hold head (six-direction strict success), on the {m['val_hold_examples']} validation examples whose hold is "
        f"known: accuracy {m['val_hold_accuracy'] * 100:.1f} %, ROC AUC {m['val_hold_auc']:.3f}; on the grasps DCoG "
        f"made (no perturbed copies) ROC AUC {m['val_hold_auc_judged']:.3f}, where the success head's AUC for the "
        f"protocol's own label is {m['val_success_auc_judged']:.3f}.",
        "",
    ]


_HOLDING_ONLY = [
    "Trained on the kept grasps that hold in all six directions only (`--holding-only`; a run made without the "
    "hold test gives none).",
    "",
]


_PROPOSAL_TARGET = [
    "Learns the maps DCoG was given (`--target proposal`): one example per attempt, the map behind the "
    "attempt's answer (rank 0), rather than the fingertip contacts of the grasp it made. DCoG does not "
    "return to its input: a grasp's own contacts, fed back, give worse grasps (the benchmark's \"only opt.\" "
    "row), so a map that led to a good answer is the one to draw.",
    "",
]


_ROUNDS_INTRO = [
    "## Training rounds",
    "",
    "Each round's benchmark row, as measured when it was trained (a round whose data came from a CVAE's",
    "own maps is a self-training round):",
    "",
]


def trained_on(config: dict, dirs: Sequence[Path]) -> list[Path]:
    """Which of the data runs ``dirs`` a training run's ``config`` names in its ``data_dir`` (by
    resolved path, else by folder name: the runs may have moved since); all of them when none match."""
    named = config["data_dir"] if isinstance(config["data_dir"], list) else [config["data_dir"]]
    paths = {Path(d).resolve() for d in named}
    used = [Path(d) for d in dirs if Path(d).resolve() in paths]
    if not used:
        folders = {Path(d).name for d in named}
        used = [Path(d) for d in dirs if Path(d).name in folders]
    return used or [Path(d) for d in dirs]


def _trained_on_line(config: dict, dirs: Sequence[Path]) -> list[str]:
    used = trained_on(config, dirs)
    return [] if len(used) == len(dirs) else [f"Trained on {', '.join(f'`{d.name}`' for d in used)} only.", ""]


def _source(config: dict) -> str:
    """Where a data run's contact maps came from, from its data card's config."""
    if config.get("proposer", "geometric") == "cvae":
        return f"self-training: maps drawn from the CVAE `{config.get('cvae_weights_hash')}` (SHA-256 prefix)"
    if config.get("styles", "plain") == "varied":
        return "the geometric proposer, each attempt in its own grasp style"
    return "the geometric proposer's one rule"


def _data_lines(name: str, data: dict) -> list[str]:
    """One data run's figures, as bullets."""
    bal = data["class_balance"]
    strict = data.get("kept_strict_success")
    lines = [
        f"**{name}** (maps from {_source(data['config'])}; seed {data['config']['seed']}):",
        "",
        f"- objects: {data['objects']} ({data['objects_with_kept_grasps']} with a kept grasp); attempts: "
        f"{data['attempts']}; grasps judged: {data['grasps_judged']}; kept: {data['kept']} "
        f"({data['keep_rate'] * 100:.1f} %)",
        "- class balance of the kept maps: " + ", ".join(f"{k} {v * 100:.2f} %" for k, v in bal.items()),
        "- fingers in contact per kept grasp: "
        + ", ".join(f"{k} {v * 100:.0f} %" for k, v in data["finger_in_contact"].items()),
        f"- kept grasps' means: volume {data['kept_means']['volume_cm3']:.2f} cm³, depth "
        f"{data['kept_means']['depth_cm']:.2f} cm, displacement {data['kept_means']['displacement_cm']:.2f} cm"
        + ("" if strict is None else f"; {strict * 100:.1f} % of them hold in all six directions"),
        f"- time: {data['seconds_total'] / 3600:.1f} worker-hours "
        f"({data['kept'] / max(1e-9, data['seconds_total'] / 3600):.0f} kept grasps per worker-hour)",
        "",
    ]
    return lines


def _pct(row: dict, key: str) -> str:
    lo, hi = row[f"{key}_ci95"]
    return f"{row[f'{key}_rate'] * 100:.1f} ({lo * 100:.0f}-{hi * 100:.0f})"


def rounds_table(rounds: list[dict]) -> list[str]:
    """The self-training table: one line per round, read from each round's benchmark results.

    rounds: dicts with "round" (its name), "data" (what it trained on, in words), "results" (a
    ``graingrasp bench grasp`` results.json) and "row" (the variant to quote, e.g. "complete").
    """
    lines = [
        "| round | trained on | cases | success % | strict % | force closure % | mean ε |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in rounds:
        table = read_json(Path(r["results"]))["table"]
        if r["row"] not in table:
            raise InputError(f"{r['results']} has no row {r['row']!r} (it has {sorted(table)})", "rounds")
        row = table[r["row"]]
        lines.append(
            f"| {r['round']} | {r['data']} | {row['cases']} | {_pct(row, 'success')} | {_pct(row, 'strict_success')} "
            f"| {_pct(row, 'force_closure')} | {row['mean_epsilon']:.3f} |"
        )
    return lines


def _view_classifier_lines(run: Path, dirs: Sequence[Path]) -> list[str]:
    """The card's section on the classifier of camera views, from its training run."""
    cfg, metrics = read_json(run / "config.json"), _metrics(run)
    best = _kept_epoch(run / "classifier.pt", metrics)
    return [
        "## Classifier for camera views",
        "",
        *_trained_on_line(cfg, dirs),
        "The classifier's recipe, with each attempt's grasps judged, with probability "
        f"{cfg['partial_views']} per epoch, on one of {cfg['partial_copies']} completed one-sided views of its object "
        "(`--partial-views`; model.cvae.partial: what a random camera 3-6 bounding radii away sees, 1-2 mm of depth "
        "noise, up to 3 % strays, the back guessed along the rays), the same view for every grasp of the attempt, "
        "labels unchanged (a grasp's outcome is on the real object). It scores the grasps of clouds that come with "
        "a camera. Kept: the best epoch by the mean validation ROC AUC of both heads on the whole clouds and on one "
        f"view of each validation attempt, {best['epoch']} (training took "
        f"{sum(m['seconds'] for m in metrics) / 60:.0f} min).",
        "",
        f"Validation ({best['val_examples']} examples), whole clouds / one view each: ROC AUC {best['val_auc']:.3f} / "
        f"{best['view_val_auc']:.3f}; hold head {best['val_hold_auc']:.3f} / {best['view_val_hold_auc']:.3f}, on the "
        f"grasps DCoG made {best['val_hold_auc_judged']:.3f} / {best['view_val_hold_auc_judged']:.3f}; its pick among "
        f"an attempt's grasps holds {best['val_hold_sibling_top1'] * 100:.1f} / "
        f"{best['view_val_hold_sibling_top1'] * 100:.1f} % of the time (a random pick "
        f"{best['val_hold_sibling_random'] * 100:.1f} %).",
        "",
    ]


def model_card(
    data_dirs: Path | Sequence[Path],
    cvae_run: Path,
    classifier_run: Path,
    commands: list[str],
    notes: list[str] | None = None,
    rounds: list[dict] | None = None,
    cvae_epoch: int | None = None,
    view_classifier_run: Path | None = None,
) -> str:
    """The card's markdown. data_dirs: the data-engine runs both parts trained on (pooled);
    rounds: the self-training table's rows (:func:`rounds_table`); cvae_epoch: the CVAE's epoch
    when it was chosen by grasping among the run's kept epochs (``epoch_NNN.pt``), not by Dice;
    view_classifier_run: the training run of the classifier for camera views, if one ships."""
    dirs = [Path(data_dirs)] if isinstance(data_dirs, (str, Path)) else [Path(d) for d in data_dirs]
    datas = [read_json(d / "data_card.json") for d in dirs]
    ccfg, kcfg = read_json(cvae_run / "config.json"), read_json(classifier_run / "config.json")
    cm, km = _metrics(cvae_run), _metrics(classifier_run)
    n = ccfg.get("val_samples", 4)
    # The epochs the runs kept (the weights files carry their epoch); the last line if absent.
    cbest = _kept_epoch(cvae_file(cvae_run, cvae_epoch), cm)
    kbest = _kept_epoch(classifier_run / "classifier.pt", km)
    lines = [
        "# Model card: the shipped CVAE and grasp classifier",
        "",
        "Both networks were trained by this project's own commands on synthetic grasps that this project's own",
        "pipeline made; no ObMan, ShapeNet or MANO data went into them. The hand is the built-in open hand.",
        "",
        *_files_section(ccfg, kcfg, cvae_run, classifier_run, cvae_epoch, view_classifier_run),
        *_data_section(dirs, datas, rounds),
        *_cvae_section(ccfg, cm, dirs, cvae_epoch, cbest, n),
        *_classifier_section(kcfg, km, dirs, kbest, view_classifier_run),
        *(["## Notes on these runs", "", *[f"- {n}" for n in notes], ""] if notes else []),
        "## Reproduce",
        "",
        "```",
        *commands,
        "```",
        "",
        *_limits_section(ccfg),
    ]
    return "\n".join(lines)


def _files_section(ccfg, kcfg, cvae_run: Path, classifier_run: Path, cvae_epoch, view_classifier_run) -> list[str]:
    """The card's "Files": each shipped network, its size and config."""
    return [
        "## Files",
        "",
        f"- `cvae.pt`: the per-fingertip contact-map CVAE (`model.cvae.network.ContactCVAE`), "
        f"{_params(cvae_file(cvae_run, cvae_epoch)):,} parameters, config `{json.dumps(ccfg['network'])}`.",
        f"- `classifier.pt`: the grasp classifier behind E_net (`model.classifier.network.GraspClassifier`), "
        f"{_params(classifier_run / 'classifier.pt'):,} parameters, config `{json.dumps(kcfg['network'])}`; it reads "
        f"{kcfg['hand_points']} fixed vertices of the hand model `{kcfg['hand_model']}` and {kcfg['object_points']} "
        "object points, so it serves that hand only (the service turns E_net off for another).",
        *(
            [
                f"- `classifier_view.pt`: the same network trained also on one-sided views, "
                f"{_params(view_classifier_run / 'classifier.pt'):,} parameters: it scores the grasps of a cloud "
                "seen from a known camera."
            ]
            if view_classifier_run is not None
            else []
        ),
        "- `completion.pt`, where it ships: the network that guesses a camera view's unseen back "
        "(`model.completion`); `graingrasp train publish-completion` ships it with its own card, "
        "`COMPLETION_CARD.md`.",
        "",
    ]


def _data_section(dirs: list[Path], datas: list[dict], rounds: list[dict] | None) -> list[str]:
    """The card's "Data": how the grasps were made, each data run, and the self-training rounds."""
    pooled = (
        [
            f"Pooled: {sum(d['kept'] for d in datas)} kept of {sum(d['grasps_judged'] for d in datas)} judged grasps, "
            f"{sum(d['seconds_total'] for d in datas) / 3600:.1f} worker-hours in all.",
            "",
        ]
        if len(datas) > 1
        else []
    )
    return [
        "## Data",
        "",
        "`graingrasp data make` on the training split of the object catalogue (pybullet_data objects and trimesh",
        "primitives, scaled to graspable sizes and posed at random); DCoG grasps from each attempt's contact map,",
        "each of a run's candidates judged by the evaluation protocol (success: penetration volume < 5 cm³ and",
        "simulation displacement < 2 cm) and annotated into per-fingertip maps (K = 50 per 3,000 points, tips",
        "within 1 cm).",
        "",
        *[line for d, data in zip(dirs, datas, strict=True) for line in _data_lines(d.name, data)],
        *pooled,
        "Validation objects (10 % of the training objects, chosen by a hash of the object id) never enter",
        "training; the test split is held out from both.",
        "",
        *(_ROUNDS_INTRO + rounds_table(rounds) + [""] if rounds else []),
    ]


def _cvae_section(ccfg: dict, cm: list[dict], dirs: list[Path], cvae_epoch, cbest: dict, n: int) -> list[str]:
    """The card's "CVAE": its training and its scores on the validation objects."""
    return [
        "## CVAE",
        "",
        *_trained_on_line(ccfg, dirs),
        *(_HOLDING_ONLY if ccfg.get("holding_only") else []),
        *(_PROPOSAL_TARGET if ccfg.get("target") == "proposal" else []),
        f"Loss 0.5 CE (class-weighted) + 0.9 Dice + 0.01 KL; Adam lr {ccfg['lr']}, batch {ccfg['batch_size']}, "
        f"{ccfg['epochs']} epochs, {ccfg['train_points']} random points of each cloud per step, random rotations; "
        f"seed {ccfg['seed']}. Kept: epoch {cbest['epoch']}, "
        + (
            f"the best by the mean contact-class Dice of the best of {n} prior samples "
            if cvae_epoch is None
            else "chosen among the run's kept epochs by grasping the validation cases (the Dice that picks the run's "
            "own best epoch does not see what makes a map graspable) "
        )
        + f"(training took {sum(m['seconds'] for m in cm) / 60:.0f} min).",
        "",
        f"Per-class scores on {cbest['grasps']} grasps of the validation objects (all 3,000 points"
        + (f"; at most {ccfg['val_limit']}, evenly spaced over them):" if ccfg.get("val_limit") else "):"),
        "",
        *_score_table(cbest, n),
        "",
        f"Mean contact-class Dice: prior {cbest['prior_mean_contact_dice']:.3f}, best of {n} "
        f"{cbest[f'best_of_{n}_mean_contact_dice']:.3f}, reconstruction {cbest['recon_mean_contact_dice']:.3f}.",
        "",
    ]


def _classifier_section(kcfg: dict, km: list[dict], dirs: list[Path], kbest: dict, view_classifier_run) -> list[str]:
    """The card's "Classifier": its training and validation, and the camera views' classifier."""
    return [
        "## Classifier",
        "",
        *_trained_on_line(kcfg, dirs),
        f"Positives: kept grasps; negatives: failed grasps and {kcfg['perturbed_per_positive']} perturbed copies per "
        "kept grasp (moved 2-4 cm in a random direction, or fingers opened half-way); each point also carries its",
        "distance to the other set;",
        f"binary cross-entropy with the positive class re-weighted; Adam lr {kcfg['lr']}, batch {kcfg['batch_size']}, "
        f"{kcfg['epochs']} epochs, random rotations; seed {kcfg['seed']}. Kept: the best epoch by validation ROC AUC, "
        f"{kbest['epoch']} (training took {sum(m['seconds'] for m in km) / 60:.0f} min).",
        "",
        f"Validation ({kbest['val_examples']} examples): accuracy {kbest['val_accuracy'] * 100:.1f} %, ROC AUC "
        f"{kbest['val_auc']:.3f}; accuracy by kind: "
        + ", ".join(
            f"{k} {v * 100:.1f} % (n={kbest['val_count_by_kind'][k]})" for k, v in kbest["val_accuracy_by_kind"].items()
        ),
        "",
        *_hold_lines(kbest),
        *([] if view_classifier_run is None else _view_classifier_lines(view_classifier_run, dirs)),
    ]


def _limits_section(ccfg: dict) -> list[str]:
    """The card's "Limits": what the networks learned from, and how to read their scores."""
    return [
        "## Limits",
        "",
        "- The grasps are DCoG's own, on simple catalogue shapes with the built-in hand: the CVAE learns "
        + (
            "which maps lead this optimizer to grasps that hold,"
            if ccfg.get("target") == "proposal"
            else "where this optimizer's successful grasps touch,"
        ),
        "  not where people touch. Users with ObMan can retrain on it (`graingrasp data obman`, docs/obman.md).",
        "- A grasp is one of several good ones, so a prior sample's Dice against one annotated grasp is low by nature;",
        "  best-of-n and the grasp benchmark (docs/results.md) are the fairer readings.",
        "",
    ]


def cvae_file(cvae_run: Path, epoch: int | None = None) -> Path:
    """The run's best weights by Dice (``cvae.pt``), or the weights it kept at ``epoch``."""
    path = cvae_run / ("cvae.pt" if epoch is None else f"epoch_{epoch:03d}.pt")
    if not path.exists():
        kept = sorted(p.name for p in cvae_run.glob("epoch_*.pt"))
        raise InputError(
            f"{path} does not exist; the run kept {kept or 'no epochs (train with --keep-every)'}", "cvae_epoch"
        )
    return path


def publish(
    data_dirs: Path | Sequence[Path],
    cvae_run: Path,
    classifier_run: Path,
    commands: list[str],
    dest: Path = WEIGHTS_DIR,
    notes: list[str] | None = None,
    rounds: list[dict] | None = None,
    cvae_epoch: int | None = None,
    view_classifier_run: Path | None = None,
) -> Path:
    """Copy the chosen weights of the runs into ``dest`` and write ``MODEL_CARD.md`` there
    (cvae_epoch, view_classifier_run: see :func:`model_card`; without a view classifier, one
    shipped before is removed, so that the card names every file)."""
    card = model_card(data_dirs, cvae_run, classifier_run, commands, notes, rounds, cvae_epoch, view_classifier_run)
    dest.mkdir(parents=True, exist_ok=True)
    shutil.copyfile(cvae_file(cvae_run, cvae_epoch), dest / SHIPPED["cvae"])
    shutil.copyfile(classifier_run / "classifier.pt", dest / SHIPPED["classifier"])
    view = dest / SHIPPED["classifier_view"]
    if view_classifier_run is not None:
        shutil.copyfile(view_classifier_run / "classifier.pt", view)
    elif view.exists():
        view.unlink()
    (dest / "MODEL_CARD.md").write_text(card)
    return dest / "MODEL_CARD.md"
