"""The walking verdict is per robot: thresholds from leg length and episode duration, and
recorded episodes of both robots that walk, stand or fall are judged as they look."""

from __future__ import annotations

from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import bipedbench  # noqa: F401
from bipedbench.analysis.walking import WalkCriteria, criteria_for, criteria_for_env, walk_verdict
from bipedbench.rollouts.rollout import make_policy

RUNS = Path(__file__).resolve().parents[2] / "benchmarks" / "runs"


def test_thresholds_scale_from_the_anchor_by_leg_length_and_duration():
    assert criteria_for(1.01, 16.5) == WalkCriteria(5.0, 10)
    assert criteria_for(1.01, 16.5, 0.0165).debounce == 3  # Walker2d's 3 steps: 49.5 ms
    atlas = criteria_for(0.870, 4.0, 0.004)
    assert (atlas.min_displacement, atlas.min_right_heel_strikes) == (4.31, 3)
    assert atlas.debounce == 12  # the same 49.5 ms at Atlas' 4 ms step
    assert atlas.debounce_seconds == WalkCriteria().debounce_seconds == pytest.approx(0.0495)
    # twice the duration: the same distance (a fall's reach is the legs'), twice the strikes;
    # four times the legs: four times the distance, half the cadence
    assert criteria_for(1.01, 33.0) == WalkCriteria(5.0, 20)
    tall = criteria_for(4 * 1.01, 16.5)
    assert (tall.min_displacement, tall.min_right_heel_strikes) == (20.0, 5)
    with pytest.raises(ValueError, match="must be > 0"):
        criteria_for(0.0, 4.0)


def _episode(env_id: str, policy, seed: int = 0):
    env = gym.make(env_id)
    try:
        if hasattr(policy, "reset"):
            policy.reset()
        obs, info = env.reset(seed=seed)
        x0, right, steps, done = info["x_position"], [bool(info["foot_contacts"][0])], 0, False
        while not done:
            obs, _, terminated, truncated, info = env.step(policy(obs))
            right.append(bool(info["foot_contacts"][0]))
            steps, done = steps + 1, terminated or truncated
        criteria = criteria_for_env(env)
        verdict = walk_verdict(x0, info["x_position"], np.array(right), criteria, terminated)
        return verdict, steps, criteria
    finally:
        env.close()


@pytest.mark.parametrize(
    ("env_id", "policy", "walks", "lasts"),
    [
        ("bipedbench/Atlas-mujoco-v0", "hold", False, 1000),  # stands the whole episode
        ("bipedbench/Atlas-pybullet-v0", "hold", False, 1000),
        ("bipedbench/Atlas-mujoco-v0", "random", False, None),  # falls
        ("bipedbench/Walker2d-pybullet-v2", "zero", False, None),  # falls
    ],
)
def test_standing_and_falling_do_not_walk(env_id, policy, walks, lasts):
    verdict, steps, criteria = _episode(env_id, make_policy(policy, seed=0))
    assert verdict.walks is walks
    if lasts:
        assert steps == lasts and abs(verdict.displacement) < 0.2
        assert verdict.right_heel_strikes < criteria.min_right_heel_strikes
    else:
        assert steps < 1000


def test_an_atlas_that_shuffles_forward_and_falls_does_not_walk():
    """Recorded from the TD3 pilot on Atlas-mujoco-v0 (evaluation at 215k steps): 3.1 m and
    9.5 right heel strikes in 1.7 s, then a fall; the Walker2d-derived distance would have
    called it a walk if it were scaled by the episode's duration."""
    atlas = criteria_for(0.870, 4.0, 0.004)
    shuffle = np.tile([True] * 20 + [False] * 25, 10)[:427]  # a strike every 45 steps
    verdict = walk_verdict(0.0, 3.14, shuffle, atlas, fell=True)
    assert verdict.right_heel_strikes >= atlas.min_right_heel_strikes
    assert not verdict.walks, "a shuffle into a fall is not a walk"
    assert not walk_verdict(0.0, 4.5, shuffle, atlas, fell=True).walks, "however far it got"
    assert walk_verdict(0.0, 4.5, shuffle, atlas, fell=False).walks


def test_the_committed_atlas_pilot_runs_and_falls_and_does_not_walk():
    """TD3 + r^d on Atlas-mujoco-v0 (the v0 pilot, best policy): it runs forward farther
    than the distance threshold and makes enough strikes, then falls before 4 s."""
    from bipedbench.training.evaluation import AgentPolicy
    from bipedbench.training.runs import restore_agent

    env = gym.make("bipedbench/Atlas-mujoco-v0")
    agent, _ = restore_agent(RUNS / "atlas-pilot-v0" / "td3_rd-mujoco-s0", env)
    policy = AgentPolicy(agent, env)
    env.close()
    verdict, steps, criteria = _episode("bipedbench/Atlas-mujoco-v0", policy)
    assert verdict.fell and steps < 1000
    assert verdict.displacement >= criteria.min_displacement  # far enough ...
    assert verdict.right_heel_strikes >= criteria.min_right_heel_strikes  # ... stepping ...
    assert not verdict.walks  # ... but it fell


def test_a_trained_walker_walks():
    from bipedbench.training.evaluation import AgentPolicy
    from bipedbench.training.runs import restore_agent

    env = gym.make("bipedbench/Walker2d-pybullet-v2")
    agent, _ = restore_agent(RUNS / "paper-v1" / "td3_rd" / "s0", env)
    policy = AgentPolicy(agent, env)  # the committed TD3 + r^d seed 0
    env.close()
    verdict, steps, criteria = _episode("bipedbench/Walker2d-pybullet-v2", policy)
    assert criteria == WalkCriteria(5.0, 10)
    assert verdict.walks and steps == 1000 and verdict.displacement > 15


def test_the_walker2d_main_job_still_walks():
    """The committed ATD3_RNN + gait reward run (the main job, seed 0): its episodes reach
    the time limit, so the fall rule leaves its verdict as it was."""
    from bipedbench.training.evaluation import AgentPolicy
    from bipedbench.training.runs import restore_agent

    env = gym.make("bipedbench/Walker2d-pybullet-v1")
    agent, _ = restore_agent(RUNS / "paper-v1" / "atd3_rnn_gait" / "s0", env)
    policy = AgentPolicy(agent, env)
    env.close()
    verdict, steps, _ = _episode("bipedbench/Walker2d-pybullet-v1", policy)
    assert not verdict.fell and steps == 1000
    assert verdict.walks
