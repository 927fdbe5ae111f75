"""CVAE inference cost on this machine: median milliseconds per 3,000-point cloud.

python bench/cvae_speed.py [--threads 2] [--samples 1] [--weights shipped|PATH|none]

With weights (the shipped ones by default) it times the trained network with its own config;
``none`` times an untrained default-config network.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import torch

from model.cvae.network import ContactCVAE
from model.cvae.weights import load_weights
from model.weights import resolve_weights


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--samples", type=int, default=1)
    ap.add_argument("--weights", default="shipped")
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    path = resolve_weights(args.weights, "cvae")
    net = (load_weights(path) if path else ContactCVAE()).eval()
    xyz = torch.randn(3000, 3) * 0.05
    for _ in range(3):
        net.sample(xyz, args.samples)
    ts = []
    for _ in range(30):
        t = time.perf_counter()
        net.sample(xyz, args.samples)
        ts.append(time.perf_counter() - t)
    n_params = sum(p.numel() for p in net.parameters())
    print(f"{n_params} parameters; median {np.median(ts) * 1e3:.1f} ms per cloud for {args.samples} sample(s)")


if __name__ == "__main__":
    main()
