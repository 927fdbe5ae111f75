"""Checkpoints of GrainGrasp's released PointCVAE (github.com/wmtlab/GrainGrasp) on this network.

Their network is ours with :meth:`CVAEConfig.graingrasp`: a T-net on the input, PointNet features
(64 per point, 512 global, the global one without ReLU), a 64-d label embedding, an encoder
(512, 256) to a 1024-d latent and a decoder (512, 256, 128, 64, 6) without BatchNorm. Feature
order matches too (global before per-point, embedding or z before features), so the mapping is a
renaming, checked shape by shape:

=======================================  =====================================
theirs (``PointCVAENet.state_dict()``)    ours (``ContactCVAE.state_dict()``)
=======================================  =====================================
``cls_embedding``                          ``embed``
``obj_encoder.stn.conv{1,2,3}``            ``features.transform.convs.{0,3,6}``
``obj_encoder.stn.bn{1,2,3}``              ``features.transform.convs.{1,4,7}``
``obj_encoder.stn.fc{1,2,3}``              ``features.transform.fcs.{0,3,6}``
``obj_encoder.stn.bn{4,5}``                ``features.transform.fcs.{1,4}``
``obj_encoder.conv1`` / ``bn1``            ``features.local.0`` / ``.1``
``obj_encoder.conv{2,3}`` / ``bn{2,3}``    ``features.glob.{0,3}`` / ``.{1,4}``
``cvae.encoder.MLP.L{i}`` / ``B{i}``       ``encoder.{3i}`` / ``encoder.{3i+1}``
``cvae.encoder.linear_means``              ``to_mu``
``cvae.encoder.linear_log_var``            ``to_logvar``
``cvae.decoder.MLP.L{i}`` (all but last)   ``decoder.{2i}``
``cvae.decoder.MLP.L{last}``               ``head``
=======================================  =====================================

Their checkpoints wrap the state_dict as ``{"network": ...}`` and may carry ``module.`` prefixes
(DataParallel) and training-only heads (``cls_decoder``, ``recon``), which their own loader drops
and so do we. Their network expects clouds as they trained it (ObMan objects in metres); ours
are centred at the centroid, which a T-net trained on ObMan also accepts up to its translation.
"""

from __future__ import annotations

import re

import torch

from ..errors import InputError
from .network import ContactCVAE, CVAEConfig

_DROPPED = ("cls_decoder", "recon")
_STN = {
    "conv1": "convs.0",
    "bn1": "convs.1",
    "conv2": "convs.3",
    "bn2": "convs.4",
    "conv3": "convs.6",
    "bn3": "convs.7",
    "fc1": "fcs.0",
    "bn4": "fcs.1",
    "fc2": "fcs.3",
    "bn5": "fcs.4",
    "fc3": "fcs.6",
}
_POINTNET = {
    "conv1": "local.0",
    "bn1": "local.1",
    "conv2": "glob.0",
    "bn2": "glob.1",
    "conv3": "glob.3",
    "bn3": "glob.4",
}


def is_graingrasp_checkpoint(blob: object) -> bool:
    sd = blob.get("network", blob) if isinstance(blob, dict) else None
    return isinstance(sd, dict) and any(isinstance(k, str) and "obj_encoder." in k for k in sd)


def _strip(sd: dict) -> dict[str, torch.Tensor]:
    out = {}
    for k, v in sd.items():
        k = k.replace("module.", "")
        if any(d in k for d in _DROPPED):
            continue
        out[k] = v
    return out


def _rename(key: str, n_decoder: int) -> str:
    m = re.fullmatch(r"cls_embedding\.(.+)", key)
    if m:
        return f"embed.{m[1]}"
    m = re.fullmatch(r"obj_encoder\.stn\.(\w+)\.(.+)", key)
    if m and m[1] in _STN:
        return f"features.transform.{_STN[m[1]]}.{m[2]}"
    m = re.fullmatch(r"obj_encoder\.(\w+)\.(.+)", key)
    if m and m[1] in _POINTNET:
        return f"features.{_POINTNET[m[1]]}.{m[2]}"
    m = re.fullmatch(r"cvae\.encoder\.MLP\.([LB])(\d+)\.(.+)", key)
    if m:
        return f"encoder.{3 * int(m[2]) + (m[1] == 'B')}.{m[3]}"
    m = re.fullmatch(r"cvae\.encoder\.linear_(means|log_var)\.(.+)", key)
    if m:
        return f"{'to_mu' if m[1] == 'means' else 'to_logvar'}.{m[2]}"
    m = re.fullmatch(r"cvae\.decoder\.MLP\.L(\d+)\.(.+)", key)
    if m:
        i = int(m[1])
        return f"head.{m[2]}" if i == n_decoder - 1 else f"decoder.{2 * i}.{m[2]}"
    raise InputError(f"unexpected key {key!r} in a GrainGrasp PointCVAE checkpoint", "weights")


def _shape(sd: dict, key: str) -> tuple[int, ...]:
    if key not in sd:
        raise InputError(f"GrainGrasp PointCVAE checkpoint lacks {key!r}", "weights")
    return tuple(sd[key].shape)


def config_from_graingrasp(sd: dict) -> CVAEConfig:
    """The architecture a GrainGrasp state_dict describes (sizes read from its tensors)."""
    sd = _strip(sd)
    enc = sorted(int(m[1]) for k in sd if (m := re.fullmatch(r"cvae\.encoder\.MLP\.L(\d+)\.weight", k)))
    dec = sorted(int(m[1]) for k in sd if (m := re.fullmatch(r"cvae\.decoder\.MLP\.L(\d+)\.weight", k)))
    if not enc or not dec:
        raise InputError("GrainGrasp PointCVAE checkpoint has no cvae.encoder/decoder MLP layers", "weights")
    n_classes = _shape(sd, f"cvae.decoder.MLP.L{dec[-1]}.weight")[0]
    if n_classes != 6:
        raise InputError(f"the checkpoint predicts {n_classes} classes; this service needs 6", "weights")
    return CVAEConfig(
        point_dims=(_shape(sd, "obj_encoder.conv1.weight")[0],),
        global_dims=(_shape(sd, "obj_encoder.conv2.weight")[0], _shape(sd, "obj_encoder.conv3.weight")[0]),
        global_relu=False,
        input_transform=any(k.startswith("obj_encoder.stn.") for k in sd),
        emb_dim=_shape(sd, "cls_embedding.weight")[1],
        encoder_dims=tuple(_shape(sd, f"cvae.encoder.MLP.L{i}.weight")[0] for i in enc),
        latent=_shape(sd, "cvae.encoder.linear_means.weight")[0],
        decoder_dims=tuple(_shape(sd, f"cvae.decoder.MLP.L{i}.weight")[0] for i in dec[:-1]),
        decoder_norm=False,
        canonical=False,
    )


def from_graingrasp(blob: dict) -> ContactCVAE:
    """A ContactCVAE holding a GrainGrasp checkpoint (``{"network": state_dict}`` or the bare state_dict)."""
    sd = _strip(blob.get("network", blob))
    cfg = config_from_graingrasp(sd)
    n_dec = len(cfg.decoder_dims) + 1
    mapped = {_rename(k, n_dec): v for k, v in sd.items()}
    model = ContactCVAE(cfg)
    try:
        model.load_state_dict(mapped, strict=True)
    except RuntimeError as exc:
        raise InputError(
            f"GrainGrasp checkpoint does not fit its own architecture: {str(exc).splitlines()[0]}", "weights"
        ) from None
    return model
