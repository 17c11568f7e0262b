"""pytest-benchmark micro-benchmarks: env step, replay sampling, one update per agent.

Not part of the test suite (``testpaths = ["tests"]``); run on its own, single-threaded so
numbers are comparable on a shared machine::

    python -m pytest benchmarks/perf/bench_micro.py --benchmark-only \\
        --benchmark-storage=benchmarks/baselines --benchmark-save=baseline
    python -m pytest benchmarks/perf/bench_micro.py --benchmark-only \\
        --benchmark-storage=benchmarks/baselines --benchmark-compare \\
        --benchmark-compare-fail=median:20%

``--benchmark-compare`` without a value compares with the newest saved run in the storage
(``benchmarks/baselines/<machine-id>/NNNN_baseline.json``); pass its number, e.g.
``--benchmark-compare=0001``, to pick one.
"""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
import torch

import bipedbench
from benchmarks.lib.isolated_update import random_batch
from bipedbench.agents import get_agent
from bipedbench.backends import BACKENDS
from bipedbench.robots.registry import ROBOTS
from bipedbench.training.buffer import ReplayBuffer


@pytest.fixture(autouse=True, scope="module")
def _one_thread() -> Iterator[None]:
    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)


@pytest.mark.parametrize("robot", ROBOTS.names())
@pytest.mark.parametrize("backend", BACKENDS.names())
def test_env_step(benchmark: Any, backend: str, robot: str) -> None:
    """One ``env.step`` with a fixed mid-range action (reset when the episode ends)."""
    env = gym.make(bipedbench.env_id(robot, backend))
    env.reset(seed=0)
    action = np.zeros(env.action_space.shape, env.action_space.dtype)

    def step() -> None:
        _, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            env.reset()

    benchmark(step)
    env.close()


@pytest.mark.parametrize("window", [1, 2])
def test_buffer_sample(benchmark: Any, window: int) -> None:
    """Sampling 100 transitions (with their observation windows) from 100k stored ones."""
    buffer = ReplayBuffer(200_000, 22, 6, window)
    rng = np.random.default_rng(0)
    for _ in range(100):  # 100 episodes of 1,000 steps
        buffer.start_episode(rng.standard_normal(22))
        for t in range(1000):
            buffer.add(rng.uniform(-1, 1, 6), 1.0, rng.standard_normal(22), False, t == 999)
    benchmark(buffer.sample, 100, rng)


@pytest.mark.parametrize("agent", ["td3", "atd3", "atd3_rnn"])
def test_update(benchmark: Any, agent: str) -> None:
    """One update at the paper's sizes on a fixed batch of 100 (two calls: one actor step)."""
    cls = get_agent(agent)
    torch.manual_seed(0)
    model = cls(22, 6, cls.config_class(), torch.device("cpu"))
    w = model.window
    batch = random_batch(w)

    def two_updates() -> None:
        model.update(batch)
        model.update(batch)

    benchmark.pedantic(two_updates, rounds=30, warmup_rounds=3)
