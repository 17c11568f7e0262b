"""The input of the isolated-update benchmarks: one random batch at the paper's sizes."""

from __future__ import annotations

import torch

from bipedbench.agents.common import Batch


def random_batch(
    window: int, obs_dim: int = 22, act_dim: int = 6, size: int = 100, seed: int = 0
) -> Batch:
    """A seeded random batch of ``size`` transitions with ``(size, window, obs_dim)`` windows
    (Walker2d's 22-dim observation and 6 actions by default; no terminal transitions)."""
    g = torch.Generator().manual_seed(seed)
    return Batch(
        torch.randn(size, window, obs_dim, generator=g),
        torch.rand(size, act_dim, generator=g) * 2 - 1,
        torch.randn(size, generator=g),
        torch.randn(size, window, obs_dim, generator=g),
        torch.ones(size),
    )
