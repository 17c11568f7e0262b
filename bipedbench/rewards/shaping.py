"""The contract between a training loop and a reward that is assigned after the fact.

The environment always returns the default reward r^d (and the test reward is always
Σ r^d). A *training* reward may add terms that are only known later — the paper's gait
reward scores a whole gait once it has ended — so a shaper sees every step of an
episode and returns corrections for transitions already stored in the replay buffer.

Indices in corrections are *episode step indices* (0 = the first transition of the
episode); the training loop maps them to replay-buffer transition ids.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np


@dataclass
class ShapedStep:
    """What a shaper says about one environment step.

    Attributes:
        reward: the training reward to store now for this step (it may still be
            corrected later).
        corrections: ``(episode_step_indices, reward_deltas)`` to add to transitions of
            this episode that are already stored (both 1-D arrays of equal length).
        terminate: end the episode here (training only, e.g. the gait reward's
            double-support rule); stored as ``terminated=True``.
        terms: per-term values of this step for logging (term name → value).
    """

    reward: float
    corrections: tuple[np.ndarray, np.ndarray] = field(
        default_factory=lambda: (np.zeros(0, np.int64), np.zeros(0, np.float64))
    )
    terminate: bool = False
    terms: dict[str, float] = field(default_factory=dict)


class RewardShaper(Protocol):
    """Turns the environment's reward and info into the training reward, step by step."""

    def reset(self) -> None:
        """Starts a new episode."""

    def step(self, env_reward: float, info: Mapping[str, Any]) -> ShapedStep:
        """Called once per environment step, in order."""

    def end_episode(self) -> tuple[np.ndarray, np.ndarray]:
        """Final corrections once the episode ended (terminated or truncated)."""


class DefaultReward:
    """Training reward = the environment's reward r^d; nothing is corrected later."""

    def reset(self) -> None:
        pass

    def step(self, env_reward: float, info: Mapping[str, Any]) -> ShapedStep:
        return ShapedStep(reward=float(env_reward))

    def end_episode(self) -> tuple[np.ndarray, np.ndarray]:
        return np.zeros(0, np.int64), np.zeros(0, np.float64)
