"""Adam for DCoG's one parameter tensor, whose rows (candidate hands) can be dropped mid-run.

The arithmetic is ``torch.optim.Adam``'s (defaults, no weight decay), step for step, so a run is
the same as with it; what differs is the cost. torch's optimizer pays a generic per-step overhead
(parameter groups, hooks, state dictionaries) for what is six in-place ops on a (B, 51) tensor;
and keeping some rows only needs the moments indexed.
"""

from __future__ import annotations

import math

import torch
from torch import Tensor


class RowAdam:
    """Adam over x (B, P); lr, betas and eps as torch's. State: the moments (B, P) and the step."""

    def __init__(self, x: Tensor, lr: float, betas: tuple[float, float] = (0.9, 0.999), eps: float = 1e-8):
        self.lr, (self.b1, self.b2), self.eps = lr, betas, eps
        self.m, self.v = x.new_zeros(x.shape), x.new_zeros(x.shape)
        self.t = 0

    def step(self, x: Tensor, grad: Tensor) -> None:
        """Update x in place (outside autograd) from its gradient (B, P)."""
        self.t += 1
        self.m.lerp_(grad, 1 - self.b1)
        self.v.mul_(self.b2).addcmul_(grad, grad, value=1 - self.b2)
        bc1, bc2 = 1 - self.b1**self.t, 1 - self.b2**self.t
        denom = (self.v.sqrt() / math.sqrt(bc2)).add_(self.eps)
        with torch.no_grad():
            x.addcdiv_(self.m, denom, value=-self.lr / bc1)

    def keep(self, rows: Tensor) -> None:
        """Go on with these rows of x only (the moments follow; the step count is shared)."""
        self.m, self.v = self.m[rows], self.v[rows]
