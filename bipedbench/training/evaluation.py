"""Deterministic evaluation of an agent on the environment's reward (the test reward r^d)."""

from __future__ import annotations

from dataclasses import dataclass

import gymnasium as gym
import numpy as np

from bipedbench.agents.common import Agent
from bipedbench.training.environment import ActionScaler, ObsWindow, episode_seed

EVAL_STREAM = 1


@dataclass
class EvalResult:
    """Returns and lengths of the evaluation episodes."""

    returns: np.ndarray
    lengths: np.ndarray

    @property
    def mean_return(self) -> float:
        return float(self.returns.mean())

    @property
    def std_return(self) -> float:
        return float(self.returns.std())

    @property
    def mean_length(self) -> float:
        return float(self.lengths.mean())


def evaluate(agent: Agent, env: gym.Env, episodes: int, seed: int) -> EvalResult:
    """Runs ``episodes`` noise-free episodes; episode i is reset with the same seed each call."""
    scale = ActionScaler(env.action_space)
    window = ObsWindow(agent.window, env.observation_space.shape[0])
    returns, lengths = np.zeros(episodes), np.zeros(episodes, np.int64)
    for i in range(episodes):
        obs, _ = env.reset(seed=episode_seed(seed, EVAL_STREAM, i))
        window.reset(obs)
        done = False
        while not done:
            obs, reward, terminated, truncated, _ = env.step(scale(agent.act(window.value)))
            window.push(obs)
            returns[i] += float(reward)
            lengths[i] += 1
            done = terminated or truncated
    return EvalResult(returns, lengths)
