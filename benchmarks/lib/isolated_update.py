"""Isolated-update benchmarks: the input (one random batch at the paper's sizes), timing, and
the useful matmul FLOPs of an update (:func:)."""

from __future__ import annotations

import itertools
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


# --- FLOPs ---------------------------------------------------------------------------
# Analytic matmul FLOPs of one update of TD3, ATD3 and ATD3_RNN (shared by the benchmarks).
#
# Counting rule (matmuls only; element-wise work, Adam and the target lerp are not counted):
# a linear layer ``in → out`` on a batch of B costs 2·B·in·out FLOPs forward, the same again for
# its weight gradient, and the same again for its input gradient when the input needs one —
# i.e. ≈ 3× the forward cost for a trained layer. Only the work the algorithm *needs* is
# counted: no input gradient into observations, and in the actor step the critics are only
# differentiated with respect to the action (forward + input gradients, no weight gradients; a
# GRU critic's observation branch is forward only). An implementation that does more (e.g.
# SB3, which also computes the critics' weight gradients in the actor step) gets no credit for
# it, so "GFLOP/s" is useful work per second. A GRU over T steps from h0 = 0 needs T input
# projections (D → 3H) and T − 1 hidden projections (H → 3H).
#


def _mlp(sizes: Sequence[int], weights: bool, first_input_grad: bool) -> float:
    """FLOPs per sample of a forward (+ backward) pass through an MLP of ``sizes``."""
    total = 0.0
    for i, (n_in, n_out) in enumerate(itertools.pairwise(sizes)):
        f = 2.0 * n_in * n_out
        total += f * (1 + weights)  # forward (+ weight gradient)
        total += f if (first_input_grad or i > 0) else 0.0  # input gradient
    return total


def _fwd(sizes: Sequence[int]) -> float:
    return sum(2.0 * a * b for a, b in itertools.pairwise(sizes))


def _gru(d: int, h: int, t: int, train: bool) -> float:
    """FLOPs per sample of a GRU (D → H) over T steps from h0 = 0; ``train``: + backward."""
    f_in, f_hh = 2.0 * t * d * 3 * h, 2.0 * (t - 1) * h * 3 * h
    if not train:
        return f_in + f_hh
    return 2 * f_in + 3 * f_hh  # weight grads of both; input grad only into h (not obs)


def update_flops(
    agent: str, obs_dim: int = 22, act_dim: int = 6, batch: int = 100, policy_delay: int = 2
) -> float:
    """Useful matmul FLOPs of one update (critic step + 1/policy_delay of an actor step)."""
    if agent in ("td3", "atd3", "sb3_td3"):
        actor = [obs_dim, 400, 300, act_dim]
        critic = [obs_dim + act_dim, 400, 300, 1]
        n_actor_critics = 2 if agent == "atd3" else 1  # ATD3's actor uses both critics
        target = _fwd(actor) + 2 * _fwd(critic)
        critic_step = 2 * _mlp(critic, weights=True, first_input_grad=False)
        actor_step = _mlp(actor, True, False) + n_actor_critics * _mlp(critic, False, True)
    elif agent == "atd3_rnn":
        t = 2
        a_head, c_head, c_act = [400, 300, act_dim], [400, 300, 1], [act_dim, 100]
        target = (
            _gru(obs_dim, 400, t, False)
            + _fwd(a_head)
            + 2 * (_gru(obs_dim, 300, t, False) + _fwd(c_act) + _fwd(c_head))
        )
        critic_train = (
            _gru(obs_dim, 300, t, True) + _mlp(c_act, True, False) + _mlp(c_head, True, True)
        )
        critic_step = 2 * critic_train
        critic_through = (
            _gru(obs_dim, 300, t, False) + _mlp(c_act, False, True) + _mlp(c_head, False, True)
        )
        actor_step = _gru(obs_dim, 400, t, True) + _mlp(a_head, True, True) + 2 * critic_through
    else:
        raise ValueError(f"unknown agent {agent!r}")
    return batch * (target + critic_step + actor_step / policy_delay)
