"""RowAdam is torch's Adam step for step, also after rows are dropped."""

import torch

from model.dcog.adam import RowAdam


def test_row_adam_equals_torch_adam_bit_for_bit():
    g = torch.Generator().manual_seed(0)
    x0 = torch.randn(6, 51, generator=g)
    ref = x0.clone().requires_grad_(True)
    ours = x0.clone().requires_grad_(True)
    opt_ref = torch.optim.Adam([ref], lr=0.01)
    opt = RowAdam(ours, 0.01)
    keep = torch.tensor([0, 2, 5])
    for i in range(40):
        target = torch.randn(ref.shape, generator=g)
        for x in (ref, ours):
            x.grad = None
            ((x - target[: len(x)]) ** 2 * torch.arange(1.0, len(x) + 1)[:, None]).sum().backward()
        opt_ref.step()
        opt.step(ours, ours.grad)
        assert torch.equal(ref, ours), i
        if i == 20:  # torch's Adam continued on the kept rows, as run_dcog did before RowAdam
            state = opt_ref.state[ref]
            ref = ref.detach()[keep].clone().requires_grad_(True)
            opt_ref = torch.optim.Adam([ref], lr=0.01)
            opt_ref.state[ref] = {k: (v[keep].clone() if k != "step" else v.clone()) for k, v in state.items()}
            ours = ours.detach()[keep].requires_grad_(True)
            opt.keep(keep)
    assert ours.shape == (3, 51)
