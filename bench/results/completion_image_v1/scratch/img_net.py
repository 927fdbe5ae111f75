"""Scratch: a U-Net that reads one camera view as a small depth image and answers the object's
thickness behind each seen point."""

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

G = 48
CH = 6  # occupancy, front depth, rim guess, x, y, extent


def prepare(q: np.ndarray, unit_m: float = 1.0):
    """q: (N, 3) camera frame -> (q, dist (N,), S, rim guess thickness (N,) in S)."""
    from model.completion.features import view_scale
    from model.dcog.occlusion import back_depths

    q = np.asarray(q, dtype=np.float64)
    dist = np.linalg.norm(q, axis=1)
    S = view_scale(q)
    return q, dist, S, (back_depths(q, unit_m) - dist) / S


def rasterise(prep, angle: float = 0.0, mirror: bool = False):
    """prep: :func:`prepare`'s -> (image (CH, G, G) float32, uv (N, 2) in [-1, 1] grid_sample coords,
    dist (N,), scale S (q's units), rim guess thickness (N,) in S)."""
    q, dist, S, guess = prep
    ab = q[:, :2] / q[:, 2:]
    c, s = np.cos(angle), np.sin(angle)
    ab = ab @ np.array([[c, -s], [s, c]]).T
    if mirror:
        ab = ab * [-1.0, 1.0]
    centre = (ab.max(0) + ab.min(0)) / 2
    half = max(float(np.abs(ab - centre).max()) * 1.08, 1e-9)
    uv = (ab - centre) / half  # [-1, 1]
    ij = np.clip(((uv + 1) / 2 * G).astype(int), 0, G - 1)
    img = np.zeros((CH, G, G), dtype=np.float64)
    cnt = np.zeros((G, G))
    np.add.at(cnt, (ij[:, 1], ij[:, 0]), 1.0)
    front = (dist - dist.mean()) / S
    np.add.at(img[1], (ij[:, 1], ij[:, 0]), front)
    np.add.at(img[2], (ij[:, 1], ij[:, 0]), guess)
    filled = cnt > 0
    img[1][filled] /= cnt[filled]
    img[2][filled] /= cnt[filled]
    img[0] = filled
    lin = (np.arange(G) + 0.5) / G * 2 - 1
    img[3] = lin[None, :]
    img[4] = lin[:, None]
    img[5] = half * dist.mean() / S
    return img.astype(np.float32), uv.astype(np.float32), dist, S, guess.astype(np.float32)


def block(a, b):
    return nn.Sequential(
        nn.Conv2d(a, b, 3, padding=1),
        nn.BatchNorm2d(b),
        nn.ReLU(),
        nn.Conv2d(b, b, 3, padding=1),
        nn.BatchNorm2d(b),
        nn.ReLU(),
    )


class UNet(nn.Module):
    def __init__(self, w=(24, 48, 96, 144)):
        super().__init__()
        self.d0 = block(CH, w[0])
        self.d1 = block(w[0], w[1])
        self.d2 = block(w[1], w[2])
        self.d3 = block(w[2], w[3])
        self.u2 = block(w[3] + w[2], w[2])
        self.u1 = block(w[2] + w[1], w[1])
        self.u0 = block(w[1] + w[0], w[0])
        self.out = nn.Conv2d(w[0], 1, 1)

    def forward(self, img, uv, guess):
        """img (B, CH, G, G), uv (B, N, 2), guess (B, N) -> thickness (B, N) in S."""
        x0 = self.d0(img)
        x1 = self.d1(F.max_pool2d(x0, 2))
        x2 = self.d2(F.max_pool2d(x1, 2))
        x3 = self.d3(F.max_pool2d(x2, 2))
        y = self.u2(torch.cat([F.interpolate(x3, scale_factor=2), x2], 1))
        y = self.u1(torch.cat([F.interpolate(y, scale_factor=2), x1], 1))
        y = self.u0(torch.cat([F.interpolate(y, scale_factor=2), x0], 1))
        m = self.out(y)  # (B, 1, G, G)
        r = F.grid_sample(m, uv[:, :, None, :], align_corners=False)[:, 0, :, 0]  # (B, N)
        return F.softplus(guess + r, beta=4.0)


class ImageCompletion:
    """A BackGuess over the U-Net (scratch)."""

    def __init__(self, net, turns=1):
        self.net = net.eval()
        self.turns = turns

    def back_depths(self, q, unit_m=1.0):
        q = np.asarray(q, dtype=np.float64)
        outs = []
        prep = prepare(q, unit_m)
        with torch.no_grad():
            for t in range(self.turns):
                img, uv, dist, S, guess = rasterise(prep, angle=2 * np.pi * t / self.turns, mirror=bool(t % 2))
                th = self.net(torch.from_numpy(img)[None], torch.from_numpy(uv)[None], torch.from_numpy(guess)[None])[
                    0
                ].numpy()
                outs.append(th)
        th = np.mean(outs, 0)
        return np.maximum(dist + th * S, dist + 0.005 / unit_m)
