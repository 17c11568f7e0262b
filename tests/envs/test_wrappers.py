"""The gait reward as a Gymnasium wrapper: same episode totals as bipedbench's trainer,
corrections paid when known, r^s termination, and use from gym.make and other libraries."""

from __future__ import annotations

import math
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import bipedbench  # noqa: F401
from bipedbench.envs.wrappers import GaitReward
from bipedbench.rewards.gait import gait_rewards
from bipedbench.rewards.spec import parse_reward_spec

PERIOD = 40


class Walking(gym.Env):
    """Reward 1 per step; right/left contacts alternating every PERIOD/2 steps (with double
    support at the switch), joint angles swinging; a 1000-step episode unless ``stand``."""

    observation_space = gym.spaces.Box(-1, 1, (1,), np.float32)
    action_space = gym.spaces.Box(-1, 1, (1,), np.float32)

    def __init__(self, stand: bool = False, steps: int = 400) -> None:
        self.stand, self.steps, self.t = stand, steps, 0

    def _info(self):
        phase = (self.t % PERIOD) / PERIOD
        right = self.stand or phase < 0.6
        left = self.stand or phase >= 0.5 or phase < 0.1
        angles = np.sin(2 * math.pi * phase + np.arange(6)) * 0.5
        return {"foot_contacts": np.array([right, left]), "joint_angles": angles}

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.t = 0
        return np.zeros(1, np.float32), self._info()

    def step(self, action):
        self.t += 1
        return np.zeros(1, np.float32), 1.0, False, self.t >= self.steps, self._info()


def run_episode(env: gym.Env) -> tuple[list[float], list[dict], bool]:
    env.reset(seed=0)
    rewards, infos, done, terminated = [], [], False, False
    while not done:
        _, r, terminated, truncated, info = env.step(np.zeros(1))
        rewards.append(r)
        infos.append(info)
        done = terminated or truncated
    return rewards, infos, terminated


def test_the_episode_total_is_the_trainers_and_credit_arrives_when_known():
    spec = parse_reward_spec("paper")
    rewards, infos, terminated = run_episode(GaitReward(Walking(), "paper"))
    assert not terminated and len(rewards) == 400
    contacts = np.array([i["foot_contacts"] for i in infos])
    angles = np.array([i["joint_angles"] for i in infos])
    offline = gait_rewards(contacts, angles, terms=spec.terms)
    expected = 400 * (1.0 - 0.5) + float(offline.total().sum())
    assert sum(rewards) == pytest.approx(expected, abs=1e-9)
    # The sparse terms show up as delayed payments, after the gaits they score.
    delayed = np.array([i["training_reward_delayed"] for i in infos])
    assert delayed.sum() == pytest.approx(offline.total().sum(), abs=1e-9)
    first = int(np.flatnonzero(delayed)[0])
    assert first > 2 * PERIOD, "nothing is paid before gaits have closed (stage 2)"
    assert {"gait_offset", "gait_rlhs", "gait_rcg"} <= set(infos[0])


def test_double_support_ends_the_episode():
    rewards, infos, terminated = run_episode(GaitReward(Walking(stand=True), "paper"))
    assert terminated and len(rewards) == 101
    assert infos[-1]["gait_rs"] == -2.0
    assert sum(rewards) == pytest.approx(101 * 0.5 - 2.0)
    # The authors' r^s: −2 on every step of the run (paid when the run ends the episode).
    rewards, _, _ = run_episode(GaitReward(Walking(stand=True), "paper_authors"))
    assert sum(rewards) == pytest.approx(101 * 0.5 - 2.0 * 101)


def test_gym_make_takes_the_reward_and_keeps_r_d_in_info():
    plain = gym.make("bipedbench/Walker2d-mujoco-v1")
    shaped = gym.make("bipedbench/Walker2d-mujoco-v1", reward="paper_rd")
    plain.reset(seed=4)
    shaped.reset(seed=4)
    for _ in range(20):
        _, r_plain, term, _, info_plain = plain.step(np.full(6, 0.1))
        _, r_shaped, _, _, info = shaped.step(np.full(6, 0.1))
        assert r_shaped == pytest.approx(r_plain - 0.5)
        assert info["reward_alive"] == info_plain["reward_alive"], "info stays r^d"
        if term:
            break
    # the wrapped env is the one under test: Gymnasium's advice to check the raw env instead
    # does not apply
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", ".*is different from the unwrapped")
        check_env(
            gym.make("bipedbench/Walker2d-pybullet-v1", reward="paper"), skip_render_check=True
        )
    with pytest.raises(ValueError, match="unknown reward term"):
        gym.make("bipedbench/Walker2d-mujoco-v1", reward="rd+fast")


def test_gait_terms_need_a_biped_env():
    env = GaitReward(gym.make("Pendulum-v1"), "paper")
    with pytest.raises(ValueError, match=r"gait terms, which need info\['foot_contacts'\]"):
        env.reset(seed=0)
    GaitReward(gym.make("Pendulum-v1"), "paper_rd").reset(seed=0)  # no gait term: fine
