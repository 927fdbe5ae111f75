"""Scratch: back error of the image guess beside the shipped learned one on a case list's views."""

import sys

import numpy as np
import torch

sys.path.insert(0, __import__("os").path.dirname(__file__))
from img_net import ImageCompletion, UNet

from model.benchmark import BenchmarkCase, BenchmarkConfig, case_view
from model.benchmark_cases import load_case_list
from model.completion.weights import LearnedCompletion
from model.dcog.occlusion import ray_completion
from model.objects.views import exit_distances

torch.set_num_threads(1)
net = UNet()
net.load_state_dict(torch.load(sys.argv[1]))
img = ImageCompletion(net, turns=int(sys.argv[3]) if len(sys.argv) > 3 else 1)
learned = LearnedCompletion.load("model/weights/completion.pt")
cfg = BenchmarkConfig(seed=0)
E = {"learned": [], "image": []}
per = []
for o, s in load_case_list(sys.argv[2]):
    mesh, points, scene, _ = case_view(BenchmarkCase(o, s), cfg, "partial camera")
    cam = scene.camera
    pick = np.random.default_rng(0).choice(len(points), 300, replace=False)
    far = exit_distances(mesh, cam, points[pick])
    known = np.isfinite(far)
    row = {}
    for name, g in (("learned", learned), ("image", img)):
        back = ray_completion(points, cam, guess=g)[pick]
        e = (np.linalg.norm(back - cam, axis=1) - far)[known] * 1000
        E[name].append(e)
        row[name] = float(np.median(np.abs(e)))
    per.append(row)
for name, es in E.items():
    e = np.concatenate(es)
    print(
        name,
        "median abs %.2f mm, mean abs %.2f, p10 %.1f p90 %.1f, within 5 mm %.0f %%, >5 mm shallow %.0f %%"
        % (
            np.median(np.abs(e)),
            np.abs(e).mean(),
            np.percentile(e, 10),
            np.percentile(e, 90),
            100 * (np.abs(e) < 5).mean(),
            100 * (e < -5).mean(),
        ),
    )
d = np.array([r["image"] - r["learned"] for r in per])
print(
    "per view image - learned median abs: median %.2f mm, image closer on %d of %d"
    % (np.median(d), (d < 0).sum(), len(d))
)
