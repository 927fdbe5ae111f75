"""GrainGrasp's released PointCVAE checkpoints on our network: a synthetic state_dict with their
names and shapes, mapped, must give what their forward computes (written out here independently)."""

import pytest
import torch
import torch.nn.functional as F

from model.cvae.compat import config_from_graingrasp, from_graingrasp
from model.cvae.network import CVAEConfig
from model.cvae.weights import load_weights
from model.errors import InputError


def _bn(sd, name, c, g):
    sd[f"{name}.weight"] = 1 + 0.1 * torch.randn(c, generator=g)
    sd[f"{name}.bias"] = 0.1 * torch.randn(c, generator=g)
    sd[f"{name}.running_mean"] = 0.1 * torch.randn(c, generator=g)
    sd[f"{name}.running_var"] = 1 + 0.1 * torch.rand(c, generator=g)
    sd[f"{name}.num_batches_tracked"] = torch.tensor(7)


def _lin(sd, name, cout, cin, g, conv=True):
    w = torch.randn(cout, cin, generator=g) / cin**0.5
    sd[f"{name}.weight"] = w[:, :, None] if conv else w
    sd[f"{name}.bias"] = 0.05 * torch.randn(cout, generator=g)


def graingrasp_state_dict(emb=64, latent=1024, seed=0, prefix="module."):
    """Names and shapes of their PointCVAENet([.., 512, 256], 1024, [512, 256, 128, 64, 6], 6, 64)."""
    g = torch.Generator().manual_seed(seed)
    sd: dict = {}
    sd["cls_embedding.weight"] = torch.randn(6, emb, generator=g)
    s = "obj_encoder.stn"
    for i, (cout, cin) in enumerate([(64, 3), (128, 64), (1024, 128)], start=1):
        _lin(sd, f"{s}.conv{i}", cout, cin, g)
        _bn(sd, f"{s}.bn{i}", cout, g)
    for i, (cout, cin) in enumerate([(512, 1024), (256, 512), (12, 256)], start=1):
        _lin(sd, f"{s}.fc{i}", cout, cin, g, conv=False)
    sd[f"{s}.fc3.weight"] *= 0.01  # a T-net near the identity, as trained ones are
    _bn(sd, f"{s}.bn4", 512, g)
    _bn(sd, f"{s}.bn5", 256, g)
    for i, (cout, cin) in enumerate([(64, 3), (128, 64), (512, 128)], start=1):
        _lin(sd, f"obj_encoder.conv{i}", cout, cin, g)
        _bn(sd, f"obj_encoder.bn{i}", cout, g)
    for i, (cout, cin) in enumerate([(512, emb + 576), (256, 512)]):
        _lin(sd, f"cvae.encoder.MLP.L{i}", cout, cin, g)
        _bn(sd, f"cvae.encoder.MLP.B{i}", cout, g)
    _lin(sd, "cvae.encoder.linear_means", latent, 256, g, conv=False)
    _lin(sd, "cvae.encoder.linear_log_var", latent, 256, g, conv=False)
    for i, (cout, cin) in enumerate([(512, latent + 576), (256, 512), (128, 256), (64, 128), (6, 64)]):
        _lin(sd, f"cvae.decoder.MLP.L{i}", cout, cin, g)
    return {prefix + k: v for k, v in sd.items()}


def _reference_decode(sd, xyz, z):
    """Their inference pass in eval mode, from the raw tensors. xyz (B, 3, N); z (B, latent)."""
    sd = {k.replace("module.", ""): v for k, v in sd.items()}

    def conv(x, n):
        return F.conv1d(x, sd[f"{n}.weight"], sd[f"{n}.bias"])

    def lin(x, n):
        return F.linear(x, sd[f"{n}.weight"], sd[f"{n}.bias"])

    def bn(x, n):
        return F.batch_norm(x, sd[f"{n}.running_mean"], sd[f"{n}.running_var"], sd[f"{n}.weight"], sd[f"{n}.bias"])

    s = "obj_encoder.stn."
    h = F.relu(bn(conv(xyz, s + "conv1"), s + "bn1"))
    h = F.relu(bn(conv(h, s + "conv2"), s + "bn2"))
    h = F.relu(bn(conv(h, s + "conv3"), s + "bn3")).max(dim=2).values
    h = F.relu(bn(lin(h, s + "fc1"), s + "bn4"))
    h = F.relu(bn(lin(h, s + "fc2"), s + "bn5"))
    h = lin(h, s + "fc3")
    rot = h[:, :9].reshape(-1, 3, 3) + torch.eye(3)
    x = (torch.bmm(xyz.transpose(1, 2), rot) + h[:, None, 9:]).transpose(1, 2)
    e = "obj_encoder."
    pf = F.relu(bn(conv(x, e + "conv1"), e + "bn1"))
    gl = F.relu(bn(conv(pf, e + "conv2"), e + "bn2"))
    gl = bn(conv(gl, e + "conv3"), e + "bn3").max(dim=2, keepdim=True).values
    c = torch.cat([gl.expand(-1, -1, pf.shape[2]), pf], dim=1)
    y = torch.cat([z[:, :, None].expand(-1, -1, c.shape[2]), c], dim=1)
    for i in range(5):
        y = conv(y, f"cvae.decoder.MLP.L{i}")
        if i < 4:
            y = F.relu(y)
    return y


def test_config_read_from_their_shapes():
    cfg = config_from_graingrasp(graingrasp_state_dict())
    assert cfg == CVAEConfig.graingrasp()
    assert config_from_graingrasp(graingrasp_state_dict(emb=128, prefix="")).emb_dim == 128


def test_mapped_checkpoint_computes_their_forward():
    sd = graingrasp_state_dict()
    model = from_graingrasp({"network": sd, "epoch": 3}).eval()
    xyz = torch.randn(2, 400, 3, generator=torch.Generator().manual_seed(1)) * 0.05
    z = torch.randn(2, 1024, generator=torch.Generator().manual_seed(2))
    with torch.no_grad():
        ours = model.decode(model.features(xyz), z)
        theirs = _reference_decode(sd, xyz.transpose(1, 2), z)
    assert ours.shape == (2, 6, 400)
    torch.testing.assert_close(ours, theirs, rtol=1e-4, atol=1e-4)
    # Training-only heads are dropped as their own loader drops them.
    sd2 = dict(sd, **{"module.cls_decoder.0.weight": torch.zeros(3), "module.recon.weight": torch.zeros(2)})
    assert sum(p.numel() for p in from_graingrasp(sd2).parameters()) == sum(p.numel() for p in model.parameters())


def test_load_weights_takes_their_checkpoint_file_and_names_what_is_wrong(tmp_path):
    sd = graingrasp_state_dict(prefix="")
    torch.save({"network": sd}, tmp_path / "model_best_val.pth")
    model = load_weights(tmp_path / "model_best_val.pth")
    assert model.cfg.latent == 1024 and not model.training
    bad = dict(sd)
    bad["cvae.decoder.MLP.L1.weight"] = torch.zeros(255, 512, 1)
    with pytest.raises(InputError, match="does not fit"):
        from_graingrasp(bad)
    extra = dict(sd, **{"obj_encoder.fstn.conv1.weight": torch.zeros(1)})
    with pytest.raises(InputError, match="unexpected key 'obj_encoder.fstn"):
        from_graingrasp(extra)
    nine = dict(sd)
    nine["cvae.decoder.MLP.L4.weight"] = torch.zeros(9, 64, 1)
    with pytest.raises(InputError, match="9 classes"):
        from_graingrasp(nine)
    missing = {k: v for k, v in sd.items() if k != "cls_embedding.weight"}
    with pytest.raises(InputError, match="lacks 'cls_embedding.weight'"):
        from_graingrasp(missing)
