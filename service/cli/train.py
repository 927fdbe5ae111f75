"""``graingrasp train cvae``: train the contact-map CVAE on the data engine's grasps (resumable)."""

from __future__ import annotations

import argparse
import json


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("train", help="train the learned parts")
    tsub = p.add_subparsers(dest="train_command", required=True)
    c = tsub.add_parser("cvae", help="the per-fingertip contact-map CVAE")
    c.add_argument("--data", required=True, help="a `graingrasp data make` output directory")
    c.add_argument("--out", required=True, help="run directory (resumes from its checkpoint)")
    c.add_argument("--epochs", type=int, default=40)
    c.add_argument("--batch-size", type=int, default=16)
    c.add_argument("--lr", type=float, default=5e-4)
    c.add_argument("--seed", type=int, default=0)
    c.add_argument("--threads", type=int, default=2)
    c.set_defaults(func=cmd_cvae)


def cmd_cvae(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from model.cvae.train import TrainConfig, train_cvae

    cfg = TrainConfig(
        data_dir=args.data, out_dir=args.out, epochs=args.epochs, batch_size=args.batch_size, lr=args.lr,
        seed=args.seed, threads=args.threads,
    )  # fmt: skip
    with tqdm(total=args.epochs, desc="epochs", unit="epoch") as bar:

        def progress(e: int, n: int, loss: float) -> None:
            bar.n = e
            bar.set_postfix(loss=f"{loss:.3f}")
            bar.refresh()

        m = train_cvae(cfg, progress)
    keys = ("epoch", "train_loss", "val_loss", "prior_mean_contact_dice", "recon_mean_contact_dice")
    print(json.dumps({k: m.get(k) for k in keys}, indent=1))
    return 0
