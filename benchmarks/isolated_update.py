"""Isolated-update benchmarks: the input (one random batch at the paper's sizes) and timing."""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable, Sequence

import torch

from bipedbench.agents import get_agent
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


def calls_per_second(fn: Callable[[], object], seconds: float, warmup: int = 10) -> float:
    """How often ``fn()`` runs per second, over ``seconds`` after ``warmup`` untimed calls."""
    for _ in range(warmup):
        fn()
    n, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        fn()
        n += 1
    return n / (time.perf_counter() - t0)


def interleaved_seconds(
    blocks_of: Sequence[Callable[[int], object]], blocks: int, per_block: int
) -> list[list[float]]:
    """Seconds per call of each candidate, one entry per block.

    ``blocks_of[i](n)`` makes ``n`` calls of candidate i. The candidates take turns in
    ``blocks`` blocks in ABBA order, each 2 untimed calls (caches) and ``per_block`` timed
    ones, so that a change in the machine's load, which lasts longer than a block, hits
    neighbouring candidates alike.
    """
    times: list[list[float]] = [[] for _ in blocks_of]
    order = list(range(len(blocks_of)))
    for block in range(blocks):
        for i in order if block % 2 == 0 else order[::-1]:
            blocks_of[i](2)
            t0 = time.perf_counter()
            blocks_of[i](per_block)
            times[i].append((time.perf_counter() - t0) / per_block)
    return times


def median_speedup(base: Sequence[float], other: Sequence[float]) -> float:
    """Median over blocks of ``base``'s time over ``other``'s (how much faster ``other`` ran)."""
    return statistics.median(b / o for b, o in zip(base, other, strict=True))


def update_rate(
    agent: str,
    seconds: float,
    obs_dim: int = 22,
    act_dim: int = 6,
) -> float:
    """Updates/s of a fresh ``agent`` (default config, CPU, ``torch.manual_seed(0)``) on one
    fixed random batch of 100: no sampling, the current torch settings."""
    cls = get_agent(agent)
    torch.manual_seed(0)
    model = cls(obs_dim, act_dim, cls.config_class(), torch.device("cpu"))
    batch = random_batch(model.window, obs_dim, act_dim)
    return calls_per_second(lambda: model.update(batch), seconds)
