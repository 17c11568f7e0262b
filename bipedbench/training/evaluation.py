"""Deterministic evaluation of an agent on the environment's reward (the test reward r^d)."""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import gymnasium as gym
import numpy as np

from bipedbench.analysis.walking import (
    VERDICT_VERSION,
    WalkVerdict,
    criteria_for_env,
    walk_verdict,
)
from bipedbench.training.environment import ActionScaler, ObsWindow, episode_seed

if TYPE_CHECKING:  # the agents import torch; the board's constants here do not need it
    from bipedbench.agents.common import Agent

EVAL_STREAM = 1
#: The board's protocol (the leaderboard's and ``bipedbench report --board-episodes``'s):
#: episode i is reset with seed BOARD_SEED + i, the same for every policy, whatever seed
#: it trained with.
BOARD_SEED = 1_000_000
BOARD_EPISODES = 100


def board_seeds(episodes: int = BOARD_EPISODES) -> list[int]:
    """Reset seeds of the board's ``episodes`` episodes."""
    return [BOARD_SEED + i for i in range(episodes)]


@dataclass
class EvalResult:
    """Returns and lengths of the evaluation episodes, and each one's ``walks`` verdict
    (:mod:`bipedbench.analysis.walking`) where the env reports positions and contacts."""

    returns: np.ndarray
    lengths: np.ndarray
    verdicts: list[WalkVerdict] | None = None

    @property
    def walks_fraction(self) -> float:
        """Fraction of episodes that walk (NaN when the env cannot tell)."""
        if not self.verdicts:
            return float("nan")
        return float(np.mean([v.walks for v in self.verdicts]))

    @property
    def time_limit_fraction(self) -> float:
        """Fraction of episodes that reached the time limit rather than fall (NaN when the
        env cannot tell)."""
        if not self.verdicts:
            return float("nan")
        return float(np.mean([not v.fell for v in self.verdicts]))

    @property
    def mean_displacement(self) -> float:
        if not self.verdicts:
            return float("nan")
        return float(np.mean([v.displacement for v in self.verdicts]))

    @property
    def mean_right_heel_strikes(self) -> float:
        if not self.verdicts:
            return float("nan")
        return float(np.mean([v.right_heel_strikes for v in self.verdicts]))

    def walks_text(self) -> str:
        """``"7/10 walk"``, or ``""`` when the env cannot tell."""
        if not self.verdicts:
            return ""
        n = len(self.verdicts)
        falls = sum(v.fell for v in self.verdicts)
        return f"{sum(v.walks for v in self.verdicts)}/{n} walk, {falls}/{n} fall"

    @property
    def mean_return(self) -> float:
        return float(self.returns.mean())

    @property
    def std_return(self) -> float:
        return float(self.returns.std())

    @property
    def mean_length(self) -> float:
        return float(self.lengths.mean())


class EvaluationTimeout(RuntimeError):
    """An evaluation ran past its deadline (:func:`evaluate`'s ``deadline``)."""


def evaluate(
    agent: Agent,
    env: gym.Env,
    episodes: int,
    seed: int,
    reset_seeds: Sequence[int] | None = None,
    deadline: float | None = None,
) -> EvalResult:
    """Runs ``episodes`` noise-free episodes; episode i is reset with the same seed each call
    (the run's evaluation seeds for ``seed``, or ``reset_seeds[i]`` when given).

    Where ``info`` has ``x_position`` and ``foot_contacts`` (every bipedbench env), each
    episode also gets its ``walks`` verdict, on the env's robot's criteria
    (:func:`bipedbench.analysis.walking.criteria_for_env`). With ``deadline`` (a
    :func:`time.monotonic` time) it raises :class:`EvaluationTimeout` once that has passed.
    """
    scale = ActionScaler(env.action_space)
    window = ObsWindow(agent.window, env.observation_space.shape[0])
    criteria = criteria_for_env(env)
    returns, lengths = np.zeros(episodes), np.zeros(episodes, np.int64)
    verdicts: list[WalkVerdict] = []
    for i in range(episodes):
        reset_seed = episode_seed(seed, EVAL_STREAM, i) if reset_seeds is None else reset_seeds[i]
        obs, info = env.reset(seed=int(reset_seed))
        tracked = "x_position" in info and "foot_contacts" in info
        x_start = info.get("x_position", 0.0)
        right = [bool(info["foot_contacts"][0])] if tracked else []
        window.reset(obs)
        done = False
        while not done:
            if deadline is not None and time.monotonic() > deadline:
                raise EvaluationTimeout(f"evaluation ran past its time budget in episode {i}")
            obs, reward, terminated, truncated, info = env.step(scale(agent.act(window.value)))
            window.push(obs)
            returns[i] += float(reward)
            lengths[i] += 1
            done = terminated or truncated
            if tracked:
                right.append(bool(info["foot_contacts"][0]))
        if tracked:
            verdicts.append(
                walk_verdict(
                    x_start, info["x_position"], np.array(right), criteria, fell=bool(terminated)
                )
            )
    return EvalResult(returns, lengths, verdicts if len(verdicts) == episodes else None)


def load_run_policy(path, env: gym.Env, which: str = "best") -> AgentPolicy:
    """The trained policy (``best`` or ``last``) of a run directory, or of a policy file in
    one (``RUN/best_policy.pt``, ``RUN/checkpoints/step_<N>.pt``), acting on ``env``.

    Raises ``FileNotFoundError`` for a missing path, ``ValueError`` for a directory that
    is not a usable run (its messages name the problem).
    """
    from pathlib import Path

    from bipedbench.training.runs import locate_run, restore_agent

    p = Path(path)
    if not p.exists():
        raise FileNotFoundError(f"no run directory or checkpoint at {p}")
    run_dir, policy = locate_run(p)
    agent, _ = restore_agent(run_dir, env, which if policy == "best" else policy)
    return AgentPolicy(agent, env)


class AgentPolicy:
    """A trained agent as an observation → action policy, keeping its observation window.

    Call :meth:`reset` before each episode; the first call after it fills the window with
    copies of the episode's first observation, as in training and evaluation.
    """

    def __init__(self, agent: Agent, env: gym.Env) -> None:
        self.agent = agent
        self._scale = ActionScaler(env.action_space)
        self._window = ObsWindow(agent.window, env.observation_space.shape[0])
        self._fresh = True

    def reset(self) -> None:
        self._fresh = True

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        window = self._window.reset(obs) if self._fresh else self._window.push(obs)
        self._fresh = False
        return self._scale(self.agent.act(window))


BOARD_FILE = "board_return.json"


def board_return(run_dir, episodes: int = BOARD_EPISODES) -> dict:
    """A run's best policy on the board's episodes, on the env it trained on: mean return,
    returns, walking fraction, mean length. Cached in ``RUN/board_return.json`` (reused only
    for the same policy step, env and episodes)."""
    import json
    from pathlib import Path

    from bipedbench.training.config import to_jsonable
    from bipedbench.training.environment import make_env
    from bipedbench.training.runs import policy_step, read_run_config, restore_agent

    run_dir = Path(run_dir)
    config = read_run_config(run_dir)
    key = {"policy_step": policy_step(run_dir, "best"), "episodes": episodes,
           "env": to_jsonable(config.env),
           "board_seed": BOARD_SEED, "verdict": VERDICT_VERSION}  # fmt: skip
    path = run_dir / BOARD_FILE
    if path.is_file():
        cached = json.loads(path.read_text())
        if {k: cached.get(k) for k in key} == key:
            return cached
    env = make_env(config.env)
    try:
        agent, _ = restore_agent(run_dir, env, "best", "cpu")
        result = evaluate(agent, env, episodes, 0, reset_seeds=board_seeds(episodes))
    finally:
        env.close()
    out = {**key, "mean_return": result.mean_return, "returns": result.returns.tolist(),
           "walks": result.walks_fraction, "time_limit": result.time_limit_fraction,
           "mean_length": result.mean_length}  # fmt: skip
    path.write_text(json.dumps(out, indent=1) + "\n")
    return out


def evaluate_run(
    run_dir,
    backend: str | None = None,
    robot: str | None = None,
    env: str | None = None,
    episodes: int = 10,
    policy: str = "best",
    seed: int | None = None,
    device: str = "auto",
) -> tuple[dict, EvalResult, list[str]]:
    """``bipedbench eval``: a run's ``best`` or ``last`` policy on ``episodes`` deterministic
    episodes of its own env or another (:func:`~bipedbench.training.runs.retarget_env`),
    reset with ``seed`` (default: the run's). Returns the JSON summary, the result and the
    notes on a changed env."""
    from pathlib import Path

    from bipedbench.training.config import ConfigError
    from bipedbench.training.environment import gym_id, make_env
    from bipedbench.training.runs import read_run_config, restore_agent, retarget_env

    if episodes <= 0:
        raise ConfigError(f"--episodes must be positive, got {episodes}")
    run_dir = Path(run_dir)
    config = read_run_config(run_dir)
    env_config, notes = retarget_env(config.env, backend, robot, env)
    environment = make_env(env_config)
    try:
        agent, step = restore_agent(run_dir, environment, policy, device)
        result = evaluate(agent, environment, episodes, config.train.seed if seed is None else seed)
    finally:
        environment.close()
    summary = {
        "run_dir": str(run_dir),
        "env": gym_id(env_config),
        "policy": policy,
        "policy_step": step,
        "episodes": episodes,
        "mean_return": result.mean_return,
        "std_return": result.std_return,
        "mean_length": result.mean_length,
        "returns": result.returns.tolist(),
        "walks": None if result.verdicts is None else [v.walks for v in result.verdicts],
        "fell": None if result.verdicts is None else [v.fell for v in result.verdicts],
        "displacement": (
            None if result.verdicts is None else [v.displacement for v in result.verdicts]
        ),
    }
    return summary, result, notes
