"""Building environments for training and evaluation, action scaling, observation windows."""

from __future__ import annotations

import dataclasses
import warnings
from typing import Any

import gymnasium as gym
import numpy as np

from bipedbench.training.config import EnvConfig


def gym_id(env: EnvConfig) -> str:
    """The Gymnasium id for ``env``: its ``env`` field, or bipedbench's id for robot × backend."""
    if env.env:
        return env.env
    try:
        from bipedbench.envs import env_id
    except ModuleNotFoundError as exc:
        if exc.name not in ("bipedbench.envs", "bipedbench"):
            raise
        raise ValueError(
            "the bipedbench robot environments (bipedbench.envs) are not in this install; "
            "pass --env ID to train on a Gymnasium environment instead"
        ) from None
    return env_id(env.robot or "", env.backend or "", env.version)  # ValueError if unknown


def resolve_version(env: EnvConfig) -> EnvConfig:
    """``env`` with its robot's latest version filled in where none is given."""
    if env.env or env.version is not None:
        return env
    from bipedbench.robots.registry import ROBOTS

    return dataclasses.replace(env, version=ROBOTS.get(env.robot or "").latest)


def make_pinned(name: str, **kwargs: Any) -> gym.Env:
    """``gymnasium.make`` of an env id whose version was chosen on purpose (a run's recorded
    env, a board table), without Gymnasium's notice that a newer version is registered."""
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", r".*is out of date\. You should consider upgrading")
        return gym.make(name, **kwargs)


def make_env(env: EnvConfig) -> gym.Env:
    """Creates the environment and checks it has 1-D bounded Box spaces."""
    name = gym_id(env)
    try:
        made = make_pinned(name, **env.env_kwargs)
    except gym.error.Error as exc:
        raise ValueError(f"cannot create environment {name!r}: {exc}") from None
    except TypeError as exc:  # a kwarg the env does not take
        raise ValueError(
            f"cannot create environment {name!r} with {env.env_kwargs}: {exc}"
        ) from None
    obs_space, act_space = made.observation_space, made.action_space
    if not (isinstance(obs_space, gym.spaces.Box) and len(obs_space.shape) == 1):
        made.close()
        raise ValueError(f"{name}: the observation space must be a 1-D Box, got {obs_space}")
    if not (isinstance(act_space, gym.spaces.Box) and len(act_space.shape) == 1):
        made.close()
        raise ValueError(f"{name}: the action space must be a 1-D Box, got {act_space}")
    if not (np.all(np.isfinite(act_space.low)) and np.all(np.isfinite(act_space.high))):
        made.close()
        raise ValueError(f"{name}: the action space must be bounded, got {act_space}")
    return made


class ActionScaler:
    """Maps agent actions in [-1, 1] linearly onto the environment's action bounds."""

    def __init__(self, space: gym.spaces.Box) -> None:
        self.low = space.low.astype(np.float64)
        self.half_range = 0.5 * (space.high.astype(np.float64) - self.low)
        self.dtype = space.dtype

    def __call__(self, action: np.ndarray) -> np.ndarray:
        return (self.low + (np.asarray(action) + 1.0) * self.half_range).astype(self.dtype)


class ObsWindow:
    """The last T observations of the current episode, as the agent sees them.

    At reset the window is filled with copies of the first observation (like the replay
    buffer's windows).
    """

    def __init__(self, window: int, obs_dim: int) -> None:
        self.value = np.zeros((window, obs_dim), np.float32)

    def reset(self, obs: np.ndarray) -> np.ndarray:
        self.value[:] = obs
        return self.value

    def push(self, obs: np.ndarray) -> np.ndarray:
        self.value[:-1] = self.value[1:].copy()
        self.value[-1] = obs
        return self.value


def episode_seed(seed: int, stream: int, episode: int) -> int:
    """Reset seed of episode ``episode`` in ``stream`` (0: training, 1: evaluation).

    Seeding every reset from (seed, stream, episode) makes each episode reproducible on its
    own, so a resumed run needs no environment RNG state.
    """
    return int(np.random.SeedSequence([seed, stream, episode]).generate_state(1)[0])
