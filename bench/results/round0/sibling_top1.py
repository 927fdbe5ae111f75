"""How often each classifier's top pick among an attempt's candidates passes (validation objects of
synthetic_v3): python sibling_top1.py WEIGHTS [WEIGHTS ...]."""

import sys

import numpy as np
import torch

from model.classifier.dataset import GraspDataset, build_examples
from model.classifier.train import roc_auc, sibling_top1
from model.classifier.weights import load_weights
from model.data.engine import hold_labels
from model.data.splits import grasp_files, split_by_object
from model.hand.asset import load_hand_asset
from model.hand.layer import HandLayer

torch.set_num_threads(1)
d = "/work/data/synthetic_v3"
files = grasp_files(d) + grasp_files(d, "negatives")
_, val = split_by_object(files, 0.1)
asset = load_hand_asset("builtin")
layer = HandLayer(asset)
for path in sys.argv[1:]:
    t = load_weights(path)
    ex = build_examples(val, layer, t.hand_ids, 0, 1, holds=hold_labels(d))
    ds = GraspDataset(ex, t.object_points, seed=0)
    with torch.no_grad():
        z = np.array([t.model.logits(ds[i][0][None], ds[i][1][None])[0].numpy() for i in range(len(ds))])
    y = np.array([e.label for e in ex])
    hold = np.array([e.hold for e in ex])
    print(
        path,
        len(ex),
        "groups",
        len(set(ds.groups.tolist())),
        "AUC",
        round(roc_auc(z[:, 0], y), 3),
        "top1 success/random",
        [round(v, 3) for v in sibling_top1(z[:, 0], y, ds.groups)],
        "top1 strict by success head",
        [round(v, 3) for v in sibling_top1(z[:, 0], hold, ds.groups)],
        "by hold head",
        [round(v, 3) for v in sibling_top1(z[:, 1], hold, ds.groups)] if z.shape[1] > 1 else "",
    )
