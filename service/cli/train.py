"""``graingrasp train cvae|classifier``: train the learned parts on a data-engine run (resumable);
``graingrasp train completion-views|completion``: the guess of a camera view's unseen back."""

from __future__ import annotations

import argparse
import json
from argparse import SUPPRESS

DEFAULT = "default: the training config's"
#: The options that map one to one onto the training configs' fields (argparse's dest names).
CVAE_FIELDS = (
    "epochs",
    "batch_size",
    "lr",
    "seed",
    "threads",
    "train_points",
    "val_limit",
    "holding_only",
    "keep_every",
    "target",
    "partial_views",
)
CLASSIFIER_FIELDS = (
    "epochs",
    "batch_size",
    "lr",
    "hand_points",
    "object_points",
    "seed",
    "threads",
    "hand_model",
    "rank_weight",
    "partial_views",
)


def _given(args: argparse.Namespace, fields: tuple[str, ...]) -> dict:
    """The options the user gave, as keyword arguments of a training config."""
    return {f: getattr(args, f) for f in fields if hasattr(args, f)}


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("train", help="train the learned parts")
    tsub = p.add_subparsers(dest="train_command", required=True)
    _register_cvae(tsub)
    _register_classifier(tsub)
    _register_completion(tsub)
    _register_publish(tsub)


def _run_parser(tsub: argparse._SubParsersAction, name: str, what: str, data: str) -> argparse.ArgumentParser:
    """A training command's parser with what each one takes: its data, its run folder, and the
    optimiser's options. Options left out keep the training config's defaults (the one place they
    are set: model.cvae.train.CVAETrainConfig, model.classifier.train.ClassifierTrainConfig)."""
    p = tsub.add_parser(name, help=what)
    p.add_argument("--data", required=True, nargs="+", help=data)
    p.add_argument("--out", required=True, help="run directory (resumes from its checkpoint)")
    for flag, kind in (("--epochs", int), ("--batch-size", int), ("--lr", float), ("--seed", int), ("--threads", int)):
        p.add_argument(flag, type=kind, default=SUPPRESS, help=DEFAULT)
    return p


def _register_cvae(tsub: argparse._SubParsersAction) -> None:
    """``train cvae``: options left out keep CVAETrainConfig's defaults."""
    c = _run_parser(
        tsub, "cvae", "the per-fingertip contact-map CVAE", "`graingrasp data make` output directories (pooled)"
    )
    c.add_argument("--train-points", type=int, default=SUPPRESS, help="points per training example (0: all)")
    c.add_argument(
        "--val-limit", type=int, default=SUPPRESS, help="score at most this many validation grasps per epoch"
    )
    c.add_argument(
        "--keep-every",
        type=int,
        default=SUPPRESS,
        help="also keep every Nth epoch's weights (epoch_NNN.pt), to choose by grasping",
    )
    c.add_argument(
        "--holding-only",
        action="store_true",
        default=SUPPRESS,
        help="train on the kept grasps that hold in all six directions only",
    )
    c.add_argument(
        "--target",
        choices=("contacts", "proposal"),
        default=SUPPRESS,
        help="contacts: each grasp's annotated fingertip contacts (the paper, the default); proposal: the map "
        "DCoG was given, one per attempt (its answer's)",
    )
    c.add_argument(
        "--partial-views",
        type=float,
        default=SUPPRESS,
        help="probability that an example is replaced by a completed one-sided view of it (default 0)",
    )
    c.set_defaults(func=cmd_cvae)


def _register_classifier(tsub: argparse._SubParsersAction) -> None:
    """``train classifier``: options left out keep ClassifierTrainConfig's defaults."""
    k = _run_parser(
        tsub,
        "classifier",
        "the grasp classifier behind E_net",
        "`graingrasp data make` output directories (grasps/ and negatives/; pooled)",
    )
    k.add_argument("--hand-points", type=int, default=SUPPRESS, help=DEFAULT)
    k.add_argument("--object-points", type=int, default=SUPPRESS, help=DEFAULT)
    k.add_argument(
        "--width",
        type=int,
        default=None,
        help="point MLP widths w, 2w, 4w (default: ClassifierConfig's)",
    )
    k.add_argument(
        "--model", dest="hand_model", default=SUPPRESS, help="hand model the grasps were made with (default: builtin)"
    )
    k.add_argument(
        "--rank-weight",
        type=float,
        default=SUPPRESS,
        help="weight of the ranking loss among each attempt's grasps (default 0: none)",
    )
    k.add_argument(
        "--no-hold-head",
        dest="hold_head",
        action="store_false",
        help="leave out the six-direction hold head (data made without the hold test)",
    )
    k.add_argument(
        "--partial-views",
        type=float,
        default=SUPPRESS,
        help="probability that an attempt's grasps are judged on a completed one-sided view of its object (default 0)",
    )
    k.set_defaults(func=cmd_classifier)


def _register_completion(tsub: argparse._SubParsersAction) -> None:
    """``train completion-views``, ``train completion`` and ``train publish-completion``."""
    v = tsub.add_parser("completion-views", help="ray-cast views of the training objects for the back-depth network")
    v.add_argument("--out", required=True, help="output folder (resumes: views already there are kept)")
    v.add_argument("--views-per-object", type=int, default=3)
    v.add_argument("--seed", type=int, default=0)
    v.add_argument("--workers", type=int, default=1, help="processes (each one torch thread)")
    v.set_defaults(func=cmd_completion_views)
    b = tsub.add_parser("completion", help="the back-depth network that guesses a camera view's unseen back")
    b.add_argument("--data", required=True, nargs="+", help="`train completion-views` folders (pooled)")
    b.add_argument("--out", required=True, help="run directory (best.pt, log.jsonl, summary.json)")
    b.add_argument("--epochs", type=int, default=SUPPRESS, help=DEFAULT)
    b.add_argument("--batch-size", type=int, default=SUPPRESS, help=DEFAULT)
    b.add_argument("--lr", type=float, default=SUPPRESS, help=DEFAULT)
    b.add_argument("--seed", type=int, default=SUPPRESS, help=DEFAULT)
    b.add_argument("--quantile", type=float, default=SUPPRESS, help="of the thickness learned; " + DEFAULT)
    b.add_argument("--local-k", type=int, default=0, help="neighbours each point reads (0: the view-wide shape only)")
    b.add_argument("--threads", type=int, default=2, help="torch threads")
    b.set_defaults(func=cmd_completion)
    pc = tsub.add_parser("publish-completion", help="ship a completion run's weights with their card")
    pc.add_argument("--views", required=True, nargs="+", help="the views folders it was trained on")
    pc.add_argument("--run", required=True, help="the `train completion` run directory")
    pc.add_argument("--dest", default=None, help="default: the package's model/weights/")
    pc.add_argument("--note", action="append", default=[], help="a line for the card's notes (repeatable)")
    pc.add_argument("--turns", type=int, default=1, help="turned reads of a view the shipped guess averages")
    pc.set_defaults(func=cmd_publish_completion)


def _register_publish(tsub: argparse._SubParsersAction) -> None:
    """``train publish``: the CVAE and classifier runs into the package, with the model card."""
    pub = tsub.add_parser("publish", help="copy trained weights into the package and write its model card")
    pub.add_argument("--data", required=True, nargs="+", help="the data runs both were trained on (pooled)")
    pub.add_argument(
        "--compact",
        nargs="+",
        default=None,
        help="where each --data run's compact log is committed, one per run (for the card)",
    )
    pub.add_argument(
        "--rounds", default=None, help='JSON list of self-training rounds: {"round", "data", "results", "row"} each'
    )
    pub.add_argument("--cvae-run", required=True)
    pub.add_argument(
        "--cvae-epoch",
        type=int,
        default=None,
        help="ship this kept epoch (epoch_NNN.pt, chosen by grasping), not the best by Dice",
    )
    pub.add_argument("--classifier-run", required=True)
    pub.add_argument(
        "--view-classifier-run", default=None, help="a classifier run trained with --partial-views, for camera views"
    )
    pub.add_argument("--dest", default=None, help="default: the package's model/weights/")
    pub.add_argument("--note", action="append", default=[], help="a line for the card's notes (repeatable)")
    pub.set_defaults(func=cmd_publish)


def reproduce_commands(
    datas: list[dict],
    ccfg: dict,
    kcfg: dict,
    compacts: list[str | None],
    dirs: list | None = None,
    cvae_epoch: int | None = None,
    vcfg: dict | None = None,
) -> list[str]:
    """The command lines that remake the data, both trainings and the card, from the runs' own
    configs. datas: each data run's data card, in training order; compacts: where each run's compact
    log is committed (None: not committed); dirs: the data runs' folders, which tell which of them
    each network's config names (None: both trained on all); cvae_epoch: the CVAE epoch shipped;
    vcfg: the config of the classifier for camera views, when one ships."""
    from model.weights.card import trained_on

    names = ["DATA"] if len(datas) == 1 else [f"DATA_{i + 1}" for i in range(len(datas))]
    lines = []
    for name, data, compact in zip(names, datas, compacts, strict=True):
        c = data["config"]
        make = (
            f"graingrasp data make --out {name} --objects 860 --attempts-per-object {c['attempts_per_object']} "
            f"--points {c['points']} --seed {c['seed']} --iterations {c['dcog']['iterations']} "
            f"--directions {c['dcog']['directions']} --styles {c.get('styles', 'plain')}"
            + (f" --cvae {c['cvae_weights']}" if c.get("proposer") == "cvae" else "")
            + " --workers 2"
        )
        if compact:
            lines += [
                f"# exactly these {data['attempts']} attempts, from the committed log:",
                f"graingrasp data expand {compact} --out {name} --points {c['points']}",
                f"# or afresh (attempt-major order; the run stopped after {data['attempts']} attempts):",
            ]
        lines.append(make)

    def data_of(cfg: dict) -> str:
        if dirs is None:
            return " ".join(names)
        used = trained_on(cfg, dirs)
        return " ".join(n for n, d in zip(names, dirs, strict=True) if d in used)

    def classifier(cfg: dict, out: str) -> str:
        return (
            f"graingrasp train classifier --data {data_of(cfg)} --out {out} --epochs {cfg['epochs']} "
            f"--batch-size {cfg['batch_size']} --lr {cfg['lr']} --hand-points {cfg['hand_points']} --object-points "
            f"{cfg['object_points']} --width {cfg['network']['point_dims'][0]} --seed {cfg['seed']}"
            + ("" if cfg["network"].get("hold_head") else " --no-hold-head")
            + (f" --rank-weight {cfg['rank_weight']}" if cfg.get("rank_weight") else "")
            + (f" --partial-views {cfg['partial_views']}" if cfg.get("partial_views") else "")
        )

    data_args = " ".join(names)
    compact_args = " ".join(c for c in compacts if c)
    lines += [
        f"graingrasp train cvae --data {data_of(ccfg)} --out runs/cvae --epochs {ccfg['epochs']} --batch-size "
        f"{ccfg['batch_size']} --lr {ccfg['lr']} --seed {ccfg['seed']} --train-points {ccfg['train_points'] or 0}"
        + (f" --val-limit {ccfg['val_limit']}" if ccfg.get("val_limit") else "")
        + (f" --keep-every {ccfg['keep_every']}" if ccfg.get("keep_every") else "")
        + (" --holding-only" if ccfg.get("holding_only") else "")
        + (f" --target {ccfg['target']}" if ccfg.get("target", "contacts") != "contacts" else "")
        + (f" --partial-views {ccfg['partial_views']}" if ccfg.get("partial_views") else ""),
        classifier(kcfg, "runs/classifier"),
        *([] if vcfg is None else [classifier(vcfg, "runs/classifier_view")]),
        f"graingrasp train publish --data {data_args} --cvae-run runs/cvae --classifier-run runs/classifier"
        + ("" if vcfg is None else " --view-classifier-run runs/classifier_view")
        + (f" --compact {compact_args}" if compact_args else "")
        + (f" --cvae-epoch {cvae_epoch}" if cvae_epoch is not None else ""),
    ]
    return lines


def cmd_publish(args: argparse.Namespace) -> int:
    from pathlib import Path

    from model.errors import InputError
    from model.weights import WEIGHTS_DIR
    from model.weights.card import publish, read_json

    data = [Path(d) for d in args.data]
    compacts = list(args.compact) if args.compact else [None] * len(data)
    if len(compacts) != len(data):
        raise InputError(
            f"--compact names {len(compacts)} logs for {len(data)} --data runs: give one per run", "compact"
        )
    cvae_run, clf_run = Path(args.cvae_run), Path(args.classifier_run)
    view_run = Path(args.view_classifier_run) if args.view_classifier_run else None
    cmds = reproduce_commands(
        [read_json(d / "data_card.json") for d in data],
        read_json(cvae_run / "config.json"),
        read_json(clf_run / "config.json"),
        compacts,
        data,
        args.cvae_epoch,
        None if view_run is None else read_json(view_run / "config.json"),
    )
    rounds = read_json(Path(args.rounds)) if args.rounds else None
    dest = Path(args.dest) if args.dest else WEIGHTS_DIR
    card = publish(data, cvae_run, clf_run, cmds, dest, args.note, rounds, args.cvae_epoch, view_run)
    print(f"wrote {card}")
    return 0


def _data(args: argparse.Namespace) -> str | list[str]:
    """One run's folder as a string (as run configs have always recorded it), several as a list."""
    return args.data[0] if len(args.data) == 1 else list(args.data)


def _epoch_bar(total: int):
    from tqdm import tqdm

    bar = tqdm(total=total, desc="epochs", unit="epoch")

    def progress(e: int, n: int, loss: float) -> None:
        bar.n = e
        bar.set_postfix(loss=f"{loss:.3f}")
        bar.refresh()

    return bar, progress


def cmd_classifier(args: argparse.Namespace) -> int:
    from model.classifier.network import ClassifierConfig
    from model.classifier.train import ClassifierTrainConfig, train_classifier

    net = (
        ClassifierConfig(hold_head=args.hold_head)
        if args.width is None
        else ClassifierConfig(
            point_dims=(args.width, 2 * args.width, 4 * args.width),
            head_dims=(2 * args.width, args.width),
            hold_head=args.hold_head,
        )
    )
    cfg = ClassifierTrainConfig(data_dir=_data(args), out_dir=args.out, network=net, **_given(args, CLASSIFIER_FIELDS))
    bar, progress = _epoch_bar(cfg.epochs)
    with bar:
        m = train_classifier(cfg, progress)
    keys = (
        "epoch",
        "train_loss",
        "val_loss",
        "val_accuracy",
        "val_auc",
        "val_accuracy_by_kind",
        "val_hold_auc",
        "val_hold_auc_judged",
        "val_success_auc_judged",
        "val_sibling_top1",
        "val_sibling_random",
        "val_hold_sibling_top1",
        "val_hold_sibling_random",
    )
    print(json.dumps({k: m.get(k) for k in keys}, indent=1))
    return 0


def cmd_cvae(args: argparse.Namespace) -> int:
    from model.cvae.train import CVAETrainConfig, train_cvae

    given = _given(args, CVAE_FIELDS)
    if given.get("train_points") == 0:
        given["train_points"] = None  # 0 on the command line: every point
    cfg = CVAETrainConfig(data_dir=_data(args), out_dir=args.out, **given)
    bar, progress = _epoch_bar(cfg.epochs)
    with bar:
        m = train_cvae(cfg, progress)
    keys = ("epoch", "train_loss", "val_loss", "prior_mean_contact_dice", "recon_mean_contact_dice")
    print(json.dumps({k: m.get(k) for k in keys}, indent=1))
    return 0


def cmd_completion_views(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from model.completion.dataset import ViewDataConfig, make_views
    from model.objects.split import object_ids

    ids = object_ids("train")
    cfg = ViewDataConfig(views_per_object=args.views_per_object, seed=args.seed)
    with tqdm(total=len(ids) * cfg.views_per_object, desc="views", unit="view") as bar:

        def progress(done: int, total: int) -> None:
            bar.n = done
            bar.refresh()

        card = make_views(ids, cfg, args.out, workers=args.workers, progress=progress)
    print(json.dumps(card, indent=1))
    return 0


def cmd_completion(args: argparse.Namespace) -> int:
    import torch

    from model.completion.network import CompletionConfig
    from model.completion.train import CompletionTrainConfig, train_completion
    from model.errors import InputError

    if args.local_k < 0:
        raise InputError(f"--local-k is {args.local_k}: give 0 or more neighbours", "local_k")
    torch.set_num_threads(args.threads)
    cfg = CompletionTrainConfig(**_given(args, ("epochs", "batch_size", "lr", "seed", "quantile")))
    net = CompletionConfig(local_k=args.local_k)
    bar, progress = _epoch_bar(cfg.epochs)
    with bar:
        summary = train_completion(
            args.data, args.out, cfg, net, progress=lambda e, n, row: progress(e, n, row["val_error"])
        )
    print(json.dumps(summary["best"], indent=1))
    return 0


def cmd_publish_completion(args: argparse.Namespace) -> int:
    from pathlib import Path

    from model.weights import WEIGHTS_DIR
    from model.weights.completion_card import publish_completion

    card = publish_completion(
        [Path(v) for v in args.views], Path(args.run), Path(args.dest or WEIGHTS_DIR), args.note, args.turns
    )
    print(card)
    return 0
