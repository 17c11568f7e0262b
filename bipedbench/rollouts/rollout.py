"""Deterministic rollouts of a policy on a bipedbench env, recorded step by step.

Core only (no simulator code): link poses come from the backend's ``link_poses()``, every
other quantity from the env's state, observation and ``info``. The recorded
:class:`Episode` is what :mod:`bipedbench.rollouts.rerun_log` writes to ``.rrd`` and
:func:`bipedbench.rollouts.rollout_plot.plot_rollout` draws.

Indexing: frame ``t = 0`` is the state after ``reset``; frame ``t ≥ 1`` the state after the
``t``-th ``env.step``. Per-frame arrays have ``T + 1`` rows, per-transition arrays (actions,
rewards) ``T`` rows, row ``t − 1`` belonging to frame ``t``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Protocol, runtime_checkable

import gymnasium as gym
import numpy as np

from bipedbench.envs.task import ACTION_DIM
from bipedbench.rewards.default import DEFAULT_TERMS

#: Short labels of the 22 observation entries (layout of ``bipedbench.BipedEnv``).
OBS_LABELS: tuple[str, ...] = (
    "z - z0",
    "sin(target angle)",
    "cos(target angle)",
    "0.3 vx",
    "0.3 vy",
    "0.3 vz",
    "roll",
    "pitch",
    *(
        f"{j} {q}"
        for j in ("rh", "rk", "ra", "lh", "lk", "la")
        for q in ("angle (norm)", "0.1 qdot")
    ),
    "right contact",
    "left contact",
)

POLICY_NAMES: tuple[str, ...] = ("random", "zero", "hold")


@runtime_checkable
class Policy(Protocol):
    """Anything that maps an observation (22,) to an action (6,) in [-1, 1].

    A stateful policy (e.g. one acting on a window of observations) may also define
    ``reset()``; :func:`run_episode` calls it before each episode.
    """

    def __call__(self, obs: np.ndarray) -> np.ndarray: ...


class RandomPolicy:
    """Uniform random actions from its own seeded generator (deterministic per seed)."""

    def __init__(self, seed: int) -> None:
        self._rng = np.random.default_rng(seed)

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        return self._rng.uniform(-1.0, 1.0, ACTION_DIM)


def zero_policy(obs: np.ndarray) -> np.ndarray:
    """No torque (torque robots) / mid-range targets (PD robots)."""
    return np.zeros(ACTION_DIM)


class HoldPolicy:
    """Holds the pose the episode starts in: the first observation's normalised joint angles
    (``obs[8:20:2]``), as a constant action for the whole episode. On a PD robot (Atlas)
    those are constant position targets at the reset pose, which stand open-loop; on a
    torque robot (Walker2d) they are merely a constant torque.

    (Feeding back the *current* angles every step instead makes a PD robot a pure damper:
    the target follows the sagging joint, and it sinks and falls.)"""

    def __init__(self) -> None:
        self._target: np.ndarray | None = None

    def reset(self) -> None:
        self._target = None

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        if self._target is None:
            self._target = np.asarray(obs[8:20:2], dtype=np.float64).copy()
        return self._target


def make_policy(name: str, seed: int = 0) -> Policy:
    """A built-in policy by name (:data:`POLICY_NAMES`); unknown names raise ``ValueError``."""
    builtin: dict[str, Callable[[], Policy]] = {
        "random": lambda: RandomPolicy(seed),
        "zero": lambda: zero_policy,
        "hold": HoldPolicy,
    }
    if name not in builtin:
        raise ValueError(f"unknown policy {name!r}; built-in: {', '.join(POLICY_NAMES)}")
    return builtin[name]()


@dataclass
class Episode:
    """One recorded episode; see the module docstring for the indexing.

    Attributes:
        robot, backend, env_id: what ran.
        policy: the policy's name (built-in name or the checkpoint path).
        seed: the env's reset seed for this episode.
        index: episode number within the rollout (0-based).
        bodies: body names, description order (the order of ``link_pos``' axis 1).
        joints: sagittal joint names, canonical order.
        feet: (right, left) foot body names.
        sim_time: (T+1,) simulated time, s.
        link_pos: (T+1, B, 3) world position of each body frame, m.
        link_quat: (T+1, B, 4) world orientation of each body frame, (w, x, y, z).
        joint_pos, joint_vel, joint_torque: (T+1, 6) rad, rad/s, N m.
        foot_contacts: (T+1, 2) bool, (right, left).
        obs: (T+1, 22) observation.
        actions: (T, 6) the actions given to ``env.step`` (before the env's clipping).
        rewards: default-reward term → (T,) per-step value.
        reward: (T,) per-step reward (sum of the terms).
        terminated, truncated, sim_unstable: how the episode ended.
    """

    robot: str
    backend: str
    env_id: str
    policy: str
    seed: int
    index: int
    bodies: tuple[str, ...]
    joints: tuple[str, ...]
    feet: tuple[str, str]
    sim_time: np.ndarray
    link_pos: np.ndarray
    link_quat: np.ndarray
    joint_pos: np.ndarray
    joint_vel: np.ndarray
    joint_torque: np.ndarray
    foot_contacts: np.ndarray
    obs: np.ndarray
    actions: np.ndarray
    rewards: dict[str, np.ndarray]
    reward: np.ndarray
    terminated: bool
    truncated: bool
    sim_unstable: bool
    meta: dict[str, Any] = field(default_factory=dict)

    @property
    def n_steps(self) -> int:
        """Number of env steps T."""
        return len(self.actions)

    @property
    def returns(self) -> np.ndarray:
        """(T,) return so far after each step."""
        return np.cumsum(self.reward)

    @property
    def total_return(self) -> float:
        return float(self.reward.sum())


def run_episode(
    env: gym.Env,
    policy: Policy,
    *,
    seed: int,
    index: int = 0,
    max_steps: int | None = None,
    policy_name: str = "policy",
) -> Episode:
    """Runs one episode from ``env.reset(seed=seed)`` and records every frame.

    Stops at termination, truncation (the env's time limit) or after ``max_steps`` steps
    (then ``truncated`` is True).
    """
    base = env.unwrapped
    backend, robot = base.backend, base.robot
    bodies = tuple(b.name for b in robot.bodies)
    frames: dict[str, list[Any]] = {k: [] for k in ("t", "pos", "quat", "q", "qd", "tau", "c", "o")}

    def record(obs: np.ndarray) -> None:
        state = base.state
        poses = backend.link_poses()
        frames["t"].append(state.time)
        frames["pos"].append([poses[b][0] for b in bodies])
        frames["quat"].append([poses[b][1] for b in bodies])
        frames["q"].append(state.joint_pos.copy())
        frames["qd"].append(state.joint_vel.copy())
        frames["tau"].append(state.joint_torque.copy())
        frames["c"].append(state.foot_contact.copy())
        frames["o"].append(np.array(obs, dtype=np.float32))

    reset = getattr(policy, "reset", None)
    if callable(reset):
        reset()
    obs, _ = env.reset(seed=seed)
    record(obs)
    actions: list[np.ndarray] = []
    terms: list[list[float]] = []
    terminated = truncated = unstable = False
    limit = max_steps if max_steps is not None else np.inf
    while len(actions) < limit:
        action = np.asarray(policy(obs), dtype=np.float64)
        obs, _, terminated, truncated, info = env.step(action)
        actions.append(action)
        terms.append([info[f"reward_{t}"] for t in DEFAULT_TERMS])
        record(obs)
        if terminated or truncated:
            unstable = bool(info["sim_unstable"])
            break
    else:
        truncated = True

    term_arr = np.asarray(terms, dtype=np.float64).reshape(-1, len(DEFAULT_TERMS))
    return Episode(
        robot=base.robot_name,
        backend=base.backend_name,
        env_id=env.spec.id if env.spec is not None else f"{base.robot_name}-{base.backend_name}",
        policy=policy_name,
        seed=seed,
        index=index,
        bodies=bodies,
        joints=tuple(robot.sagittal_joints),
        feet=tuple(robot.feet),
        sim_time=np.asarray(frames["t"], dtype=np.float64),
        link_pos=np.asarray(frames["pos"], dtype=np.float64),
        link_quat=np.asarray(frames["quat"], dtype=np.float64),
        joint_pos=np.asarray(frames["q"], dtype=np.float64),
        joint_vel=np.asarray(frames["qd"], dtype=np.float64),
        joint_torque=np.asarray(frames["tau"], dtype=np.float64),
        foot_contacts=np.asarray(frames["c"], dtype=bool),
        obs=np.asarray(frames["o"], dtype=np.float32),
        actions=np.asarray(actions, dtype=np.float64).reshape(-1, ACTION_DIM),
        rewards={t: term_arr[:, i].copy() for i, t in enumerate(DEFAULT_TERMS)},
        reward=term_arr.sum(axis=1),
        terminated=bool(terminated),
        truncated=bool(truncated),
        sim_unstable=unstable,
    )


def run_rollout(
    env: gym.Env,
    policy: Policy,
    *,
    episodes: int = 1,
    seed: int = 0,
    max_steps: int | None = None,
    policy_name: str = "policy",
) -> list[Episode]:
    """``episodes`` episodes, episode ``i`` reset with seed ``seed + i``."""
    if episodes < 1:
        raise ValueError(f"episodes must be >= 1, got {episodes}")
    if max_steps is not None and max_steps < 1:
        raise ValueError(f"max_steps must be >= 1, got {max_steps}")
    return [
        run_episode(
            env, policy, seed=seed + i, index=i, max_steps=max_steps, policy_name=policy_name
        )
        for i in range(episodes)
    ]


def make_env(robot: str, backend: str, **kwargs: Any) -> gym.Env:
    """``gymnasium.make`` of the bipedbench env (with env ``kwargs``); unknown names raise
    ``ValueError``."""
    import bipedbench

    return gym.make(bipedbench.env_id(robot, backend), **kwargs)


@dataclass(frozen=True)
class GaitAnalysis:
    """The gait reward of an episode, computed after the fact, on the ``step`` indexing.

    Attributes:
        terms: gait term name → (T,) per-step value (row ``t − 1`` belongs to step ``t``).
        right_strikes, left_strikes: steps of the (debounced) heel strikes.
        double_support_end: the step at which r^s would end the episode, or None.
    """

    terms: dict[str, np.ndarray]
    right_strikes: np.ndarray
    left_strikes: np.ndarray
    double_support_end: int | None


def gait_analysis(episode: Episode) -> GaitAnalysis | None:
    """Gait terms and events of ``episode``; None when ``bipedbench.rewards.gait`` is absent."""
    try:
        from bipedbench.rewards.gait import gait_rewards
    except ImportError:
        return None
    # The gait reward indexes transitions (state after each action): frames 1..T.
    g = gait_rewards(episode.foot_contacts[1:], episode.joint_pos[1:])
    end = getattr(g, "terminated_at", None)
    return GaitAnalysis(
        terms={k: np.asarray(v, dtype=np.float64) for k, v in g.terms.items()},
        right_strikes=np.asarray(getattr(g, "right_strikes", ()), dtype=np.int64) + 1,
        left_strikes=np.asarray(getattr(g, "left_strikes", ()), dtype=np.int64) + 1,
        double_support_end=None if end is None else int(end) + 1,
    )
