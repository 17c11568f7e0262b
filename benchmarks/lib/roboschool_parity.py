"""Live parity of ``bipedbench/Walker2d-pybullet-v2`` with Roboschool's walker (the
machinery, beside the benchmark that uses it: ``benchmarks/experiments/roboschool_parity.py``
prints the table, and with ``--check`` is what ``tests/envs/test_walker2d_v1.py`` runs).

Runs pybullet_envs' ``Walker2DBulletEnv-v0`` and ``bipedbench/Walker2d-pybullet-v2`` with
``joint_ranges="roboschool"`` side by side in one process: paired episodes (bipedbench
starts from the joint angles Roboschool's seeded reset drew, and both get the same
actions) for open-loop policies, then independent episodes of the random and zero
policies on each env's own seeds. Installs nothing; it needs pybullet_envs (shipped with
pybullet) and gym 0.23.1 with pkg_resources, which the test extra brings
(``pip install -e '.[test]'``), or by hand::

    pip install "setuptools<81"   # pybullet_envs imports pkg_resources
    pip install gym==0.23.1       # the gym pybullet_envs registers with

    python -m benchmarks.experiments.roboschool_parity --write

Target: |paired return difference| ≤ 0.1 per policy; the independent mean
random and zero returns within one standard error of each other.
"""

from __future__ import annotations

import contextlib
import io
import math
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field

import gymnasium
import numpy as np

from bipedbench.rewards.default import DEFAULT_TERMS
from bipedbench.robots.walker2d import STOCK_SIGNS

ROBOSCHOOL_ID = "Walker2DBulletEnv-v0"
BIPEDBENCH_ID = "bipedbench/Walker2d-pybullet-v2"
MAX_STEPS = 1000
TOLERANCE = 0.1  # |paired return difference|
DT = 0.0165
#: Roboschool's joint signs in bipedbench's flexion-positive convention (rh … la).
SIGNS = np.array([STOCK_SIGNS[k] for _ in range(2) for k in ("hip", "knee", "ankle")])

Policy = Callable[[int, np.random.Generator], np.ndarray]


def _sine(t: int, _rng: np.random.Generator) -> np.ndarray:
    """Legs in anti-phase at 1 Hz, amplitude 0.6; knees and ankles a quarter period later."""
    phase = 2 * math.pi * t * DT
    offsets = np.array([0.0, 0.5, 1.0, math.pi, math.pi + 0.5, math.pi + 1.0])
    return 0.6 * np.sin(phase + offsets)


POLICIES: dict[str, Policy] = {
    "random": lambda _t, rng: rng.uniform(-1.0, 1.0, 6),
    "zero": lambda _t, _rng: np.zeros(6),
    "const +0.3": lambda _t, _rng: np.full(6, 0.3),
    "const -0.3": lambda _t, _rng: np.full(6, -0.3),
    "const +1": lambda _t, _rng: np.ones(6),
    "const -1": lambda _t, _rng: -np.ones(6),
    "sine": _sine,
}


def roboschool_available() -> str | None:
    """``None`` when pybullet_envs' walker can be made here, else why not."""
    try:
        make_roboschool().close()
    except Exception as exc:  # any import or registration failure means "not here"
        return f"{type(exc).__name__}: {exc}"
    return None


def make_roboschool():
    """pybullet_envs' ``Walker2DBulletEnv-v0``, unwrapped (no TimeLimit: we count steps).

    Reset once before use: the first reset after loading reads the link poses from before
    the joints were reset, so its first progress term is off (by up to ≈ 0.13).
    """
    with warnings.catch_warnings(), contextlib.redirect_stdout(io.StringIO()):
        warnings.simplefilter("ignore")
        import gym
        import pybullet_envs  # noqa: F401  (registers the Bullet envs with gym)

        env = gym.make(ROBOSCHOOL_ID).unwrapped
        env.reset()
        return env


def make_bipedbench() -> gymnasium.Env:
    return gymnasium.make(BIPEDBENCH_ID, joint_ranges="roboschool").unwrapped


@dataclass
class Episode:
    """One episode: its length, per-term returns and mean |joint speed| (rad/s)."""

    length: int = 0
    terms: np.ndarray = field(default_factory=lambda: np.zeros(len(DEFAULT_TERMS)))
    abs_speed_sum: np.ndarray = field(default_factory=lambda: np.zeros(6))
    max_obs_diff: float = 0.0
    max_joint_diff: float = 0.0
    """Largest |Δ| of the six joint angles and speeds, as the two simulators hold them."""

    @property
    def total(self) -> float:
        return float(self.terms.sum())

    @property
    def joint_speed(self) -> np.ndarray:
        """Mean |q̇| over the episode, hip / knee / ankle (both legs pooled)."""
        per_joint = self.abs_speed_sum / max(self.length, 1)
        return (per_joint[:3] + per_joint[3:]) / 2


def _roboschool_reset(rs, seed: int) -> tuple[np.ndarray, np.ndarray]:
    with contextlib.redirect_stdout(io.StringIO()):
        rs.seed(seed)
        obs = rs.reset()
    start = np.array([j.get_position() for j in rs.robot.ordered_joints])
    return obs, start * SIGNS  # into bipedbench's convention


def paired_episode(rs, env: gymnasium.Env, policy: Policy, seed: int) -> tuple[Episode, Episode]:
    """Roboschool and bipedbench from the same start angles under the same actions."""
    rs_obs, start = _roboschool_reset(rs, seed)
    obs, _ = env.reset(seed=seed, options={"joint_angles": start})
    rng = np.random.default_rng(seed)
    ours, theirs = Episode(), Episode()
    ours.max_obs_diff = theirs.max_obs_diff = float(np.abs(obs - rs_obs).max())
    done_rs = done_bb = False
    for t in range(MAX_STEPS):
        a = policy(t, rng)
        if not done_rs:
            rs_obs, _, done_rs, _ = rs.step(a)
            theirs.terms += rs.rewards
            theirs.abs_speed_sum += np.abs(rs_obs[9:20:2]) / 0.1
            theirs.length += 1
        if not done_bb:
            obs, _, term, _, info = env.step(a)
            done_bb = term
            ours.terms += [info[f"reward_{k}"] for k in DEFAULT_TERMS]
            ours.abs_speed_sum += np.abs(obs[9:20:2]) / 0.1
            ours.length += 1
        if not (done_rs or done_bb):
            ours.max_obs_diff = max(ours.max_obs_diff, float(np.abs(obs - rs_obs).max()))
            ours.max_joint_diff = max(ours.max_joint_diff, _joint_diff(rs, env))
        if done_rs and done_bb:
            break
    return ours, theirs


def _joint_diff(rs, env: gymnasium.Env) -> float:
    """Max |Δ| of joint angles and speeds read from the two simulators (knee sign undone)."""
    theirs = np.array([j.get_state() for j in rs.robot.ordered_joints]) * SIGNS[:, None]
    state = env.unwrapped.state
    ours = np.stack([state.joint_pos, state.joint_vel], axis=1)
    return float(np.abs(theirs - ours).max())


def own_episode(env, policy: Policy, seed: int, roboschool: bool) -> Episode:
    """An episode on the env's own seeded reset (independent seeds, not paired)."""
    rng = np.random.default_rng(seed + 10**6)
    if roboschool:
        _roboschool_reset(env, seed)
    else:
        env.reset(seed=seed)
    ep = Episode()
    for t in range(MAX_STEPS):
        a = policy(t, rng)
        if roboschool:
            obs, _, done, _ = env.step(a)
            ep.terms += env.rewards
        else:
            obs, _, done, _, info = env.step(a)
            ep.terms += [info[f"reward_{k}"] for k in DEFAULT_TERMS]
        ep.abs_speed_sum += np.abs(obs[9:20:2]) / 0.1
        ep.length += 1
        if done:
            break
    return ep


@dataclass
class PairedRow:
    policy: str
    episodes: int
    max_return_diff: float
    mean_return_diff: float
    median_return_diff: float
    over_tolerance: int
    max_length_diff: int
    max_obs_diff: float
    max_joint_diff: float
    roboschool: list[Episode]
    bipedbench: list[Episode]


def paired_rows(episodes: dict[str, int], seed: int = 0) -> list[PairedRow]:
    """Paired episodes for every policy in ``episodes`` (policy name → count)."""
    rs, env = make_roboschool(), make_bipedbench()
    rows = []
    try:
        for name, n in episodes.items():
            pairs = [paired_episode(rs, env, POLICIES[name], seed + i) for i in range(n)]
            diffs = np.array([abs(a.total - b.total) for a, b in pairs])
            rows.append(
                PairedRow(
                    policy=name,
                    episodes=n,
                    max_return_diff=float(diffs.max()),
                    mean_return_diff=float(diffs.mean()),
                    median_return_diff=float(np.median(diffs)),
                    over_tolerance=int((diffs > TOLERANCE).sum()),
                    max_length_diff=max(abs(a.length - b.length) for a, b in pairs),
                    max_obs_diff=max(a.max_obs_diff for a, _ in pairs),
                    max_joint_diff=max(a.max_joint_diff for a, _ in pairs),
                    bipedbench=[a for a, _ in pairs],
                    roboschool=[b for _, b in pairs],
                )
            )
    finally:
        rs.close()
        env.close()
    return rows


def mean_se(values: list[float]) -> tuple[float, float]:
    x = np.asarray(values)
    return float(x.mean()), float(x.std(ddof=1) / math.sqrt(len(x)))


def independent(policy: str, n: int) -> tuple[list[Episode], list[Episode]]:
    """``n`` episodes of ``policy`` on each env's own seeds 0…n−1 (Roboschool, bipedbench)."""
    rs, env = make_roboschool(), make_bipedbench()
    try:
        theirs = [own_episode(rs, POLICIES[policy], s, roboschool=True) for s in range(n)]
        ours = [own_episode(env, POLICIES[policy], s, roboschool=False) for s in range(n)]
    finally:
        rs.close()
        env.close()
    return theirs, ours
