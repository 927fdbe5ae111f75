"""Scratch: train the U-Net on img_views folders."""

import glob
import hashlib
import json
import sys
import time

import numpy as np
import torch

sys.path.insert(0, __import__("os").path.dirname(__file__))
from img_net import UNet, prepare, rasterise

torch.set_num_threads(int(__import__("os").environ.get("THREADS", "2")))
data, out, epochs = sys.argv[1], sys.argv[2], int(sys.argv[3])
files = sorted(f for f in glob.glob(data + "/*.npz") if not f.endswith(".tmp.npz"))


def held(o):
    return int(hashlib.sha256(o.encode()).hexdigest()[:4], 16) % 10 == 0


views = []
for f in files:
    z = np.load(f)
    q = z["q"].astype(np.float64)
    far = z["far"].astype(np.float64)
    views.append((str(z["object_id"]), prepare(q), far))
train = [v for v in views if not held(v[0])]
val = [v for v in views if held(v[0])]
print(len(train), len(val), flush=True)
K = 1024


def example(v, rng, aug):
    o, prep, far = v
    q = prep[0]
    ang = rng.uniform(0, 2 * np.pi) if aug else 0.0
    mir = bool(rng.integers(2)) if aug else False
    img, uv, dist, S, guess = rasterise(prep, ang, mir)
    t = (far - dist) / S
    pick = rng.choice(len(q), K, replace=len(q) < K)
    return img, uv[pick], guess[pick], t[pick].astype(np.float32)


rng = np.random.default_rng(0)
val_ex = [example(v, np.random.default_rng(i), False) for i, v in enumerate(val)]


def batch(exs):
    return [torch.from_numpy(np.stack(x)) for x in zip(*exs, strict=True)]


torch.manual_seed(0)
net = UNet()
opt = torch.optim.AdamW(net.parameters(), 2e-3, weight_decay=1e-4)
sched = torch.optim.lr_scheduler.CosineAnnealingLR(opt, epochs)
best = 1e9
t0 = time.time()


def evaluate():
    net.eval()
    errs = []
    gerrs = []
    with torch.no_grad():
        for i in range(0, len(val_ex), 32):
            img, uv, g, t = batch(val_ex[i : i + 32])
            p = net(img, uv, g)
            ok = torch.isfinite(t)
            errs.append((p - t).abs()[ok])
            gerrs.append((g - t).abs()[ok])
    net.train()
    return torch.cat(errs).mean().item(), torch.cat(gerrs).mean().item()


for ep in range(1, epochs + 1):
    order = rng.permutation(len(train))
    tl = []
    for i in range(0, len(order), 32):
        exs = [example(train[j], rng, True) for j in order[i : i + 32]]
        img, uv, g, t = batch(exs)
        p = net(img, uv, g)
        ok = torch.isfinite(t)
        loss = torch.nn.functional.smooth_l1_loss(p[ok], t[ok], beta=0.05)
        opt.zero_grad()
        loss.backward()
        opt.step()
        tl.append(loss.item())
    sched.step()
    ve, ge = evaluate()
    rec = {
        "epoch": ep,
        "train_loss": float(np.mean(tl)),
        "val_error": ve,
        "val_guess_error": ge,
        "seconds": time.time() - t0,
    }
    print(json.dumps(rec), flush=True)
    with open(out + ".log.jsonl", "a") as f:
        f.write(json.dumps(rec) + "\n")
    if ve < best:
        best = ve
        torch.save(net.state_dict(), out + ".pt")
