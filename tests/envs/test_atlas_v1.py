"""Atlas-v1: the authors' Webots servos and task, read back from each simulator.

The law (``bipedbench.robots.description.ServoActuator``): at every physics step the joint
motor is commanded v = clip(10 · (target − q), ±12 rad/s) and holds it with at most the
motor's torque (hip 260, knee 220, ankle 220 N m). So a small step of the target is followed
as a first-order lag of 0.1 s, a large one at 12 rad/s, and a load above the limit saturates
the motor at exactly its limit. The tests drive the right leg's joints with the foot lifted
(hip 0.8, knee 1.2 rad: the robot stands on its left leg), where nothing but the motor moves
the ankle, and compare the two simulators on a squat.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from bipedbench.envs import BipedEnv
from bipedbench.rewards.default import DEFAULT_TERMS
from bipedbench.robots.atlas import ATLAS, ATLAS_V1, WEBOTS_MAX_TORQUE
from tests.conftest import BACKEND_NAMES

LIFT_STEPS = 250  # 1 s: the lifted leg has settled (its joints within 1 mrad)


def _drive(backend: str, targets: np.ndarray, **env_kwargs) -> dict[str, np.ndarray]:
    """Steps Atlas-v1 through joint targets (T, 6) rad; the states after each step."""
    env = BipedEnv("atlas", backend, "v1", **env_kwargs)
    try:
        env.reset(seed=0)
        mid, half = ATLAS_V1.joint_range_scale()
        rows = []
        for target in targets:
            _, _, terminated, _, _ = env.step(np.clip((target - mid) / half, -1, 1))
            s = env.state
            rows.append((s.joint_pos.copy(), s.joint_vel.copy(), s.joint_torque.copy(),
                         s.torso_pos[2], terminated))  # fmt: skip
            if terminated:
                break
    finally:
        env.close()
    q, qd, tau, z, fell = (np.array(c) for c in zip(*rows, strict=True))
    return {"q": q, "qd": qd, "tau": tau, "z": z, "fell": fell}


def _lifted_then(ankle_from: float, ankle_to: float, steps: int) -> np.ndarray:
    """Right hip 0.8, knee 1.2 rad (foot in the air) for LIFT_STEPS, then an ankle step."""
    targets = np.zeros((LIFT_STEPS + steps, 6))
    targets[:, 0], targets[:, 1] = 0.8, 1.2
    targets[:LIFT_STEPS, 2], targets[LIFT_STEPS:, 2] = ankle_from, ankle_to
    return targets


def test_v1_keeps_v0_s_robot_and_takes_the_webots_motors():
    assert ATLAS_V1.bodies == ATLAS.bodies  # masses, inertias, geometry: unchanged
    assert ATLAS_V1.joint_ranges().tolist() == ATLAS.joint_ranges().tolist()
    limits = [a.max_torque for a in ATLAS_V1.actuators]
    assert limits == [WEBOTS_MAX_TORQUE[k] for k in ("hpy", "kny", "aky")] * 2
    assert limits == [260.0, 220.0, 220.0] * 2
    assert {(a.gain, a.max_velocity) for a in ATLAS_V1.actuators} == {(10.0, 12.0)}


@pytest.mark.parametrize("backend", BACKEND_NAMES)
def test_a_step_target_is_a_first_order_lag_of_a_tenth_of_a_second(backend):
    run = _drive(backend, _lifted_then(0.0, 0.1, 100))
    assert not run["fell"].any()
    ankle = run["q"][LIFT_STEPS - 1 :, 2] - run["q"][LIFT_STEPS - 1, 2]
    t = 0.004 * np.arange(len(ankle))
    expected = 0.1 * (1 - np.exp(-10 * t))
    # the motor holds the commanded velocity, so the error decays as e^(−10 t)
    assert ankle[25] == pytest.approx(0.1 * (1 - math.exp(-1)), rel=0.03)  # t = 0.1 s
    np.testing.assert_allclose(ankle, expected, atol=0.003)


@pytest.mark.parametrize("backend", BACKEND_NAMES)
def test_a_large_step_moves_at_the_12_rad_per_s_cap(backend):
    run = _drive(backend, _lifted_then(-0.7, 0.7, 40))
    speed = run["qd"][LIFT_STEPS:, 2]
    assert speed.max() == pytest.approx(12.0, abs=0.1)  # 10 · 1.4 rad would be 14 rad/s
    assert speed.max() < 12.05


@pytest.mark.parametrize("backend", BACKEND_NAMES)
def test_a_load_above_the_limit_saturates_at_the_limit(backend):
    """Motors at a tenth of their strength cannot hold the robot up: it falls, and every
    motor's torque stays at or under its (scaled) limit, the hips' and knees' reaching it."""
    run = _drive(backend, np.zeros((1000, 6)), perturbation={"motor_scale": 0.1})
    limits = 0.1 * np.array([260.0, 220.0, 220.0] * 2)
    peak = np.abs(run["tau"]).max(axis=0)
    assert (peak <= limits * (1 + 1e-9)).all()
    np.testing.assert_allclose(peak[[0, 1, 3, 4]], limits[[0, 1, 3, 4]], rtol=1e-6)
    assert run["fell"][-1], "the robot should have fallen"


@pytest.mark.parametrize("backend", BACKEND_NAMES)
def test_the_held_reset_pose_stands_the_whole_episode(backend):
    env = BipedEnv("atlas", backend, "v1")
    try:
        obs, info = env.reset(seed=0)
        assert env.state.joint_pos.tolist() == [0.0] * 6  # the authors' reset: q = 0
        hold = obs[8:20:2].copy()
        for _ in range(1000):
            obs, _, terminated, _, info = env.step(hold)
            assert not terminated
        assert abs(info["x_position"]) < 0.02
        assert env.state.torso_pos[2] > 0.93
    finally:
        env.close()


def test_the_two_simulators_agree_on_an_open_loop_squat():
    """A 2 s squat (hip θ, knee 2θ, ankle θ, θ up to 0.3 rad) on both simulators."""
    t = 0.004 * np.arange(1, 501)
    theta = 0.15 * (1 - np.cos(np.pi * t))
    squat = np.stack([theta, 2 * theta, theta] * 2, axis=1)
    mj, pb = _drive("mujoco", squat), _drive("pybullet", squat)
    assert not mj["fell"].any() and not pb["fell"].any()
    assert np.abs(mj["q"] - pb["q"]).max() < 0.05  # rad (measured: ankles 0.034)
    assert np.abs(mj["z"] - pb["z"]).max() < 0.015  # m (measured: 0.009)
    # and both follow the targets the way the law says (a lag, not a PD's sag)
    for run in (mj, pb):
        assert np.abs(run["q"] - squat).max() < 0.12


@pytest.mark.parametrize("backend", BACKEND_NAMES)
def test_v1_task_the_authors_reward_and_reset(backend):
    """Resets are q = 0 with no noise (any seed), the alive rule is the pelvis above 0.5 m,
    feet collisions cost nothing, and electricity is computed from the motors' torques."""
    env = BipedEnv("atlas", backend, "v1")
    try:
        first = [env.reset(seed=s)[0] for s in (0, 1, 7)]
        assert all(np.array_equal(first[0], o) for o in first)
        rng = np.random.default_rng(0)
        _, half = ATLAS_V1.joint_range_scale()
        speeds = 0.5 * 0.004 / half
        for _ in range(300):
            _, reward, terminated, truncated, info = env.step(rng.uniform(-1, 1, 6))
            terms = [info[f"reward_{t}"] for t in DEFAULT_TERMS]
            assert reward == pytest.approx(sum(terms), abs=1e-12)
            s = env.state
            effort = s.joint_torque / np.array([260.0, 220.0, 220.0] * 2)
            electricity = (-2.0 * np.abs(effort * speeds * s.joint_vel).mean()
                           - 0.1 * (effort**2).mean())  # fmt: skip
            assert info["reward_electricity"] == pytest.approx(electricity, rel=1e-9, abs=1e-12)
            assert info["reward_feet_collision"] == 0.0
            alive = s.torso_pos[2] > 0.5 and abs(s.torso_rpy[1]) < 1.0
            assert info["reward_alive"] == (1.0 if alive else -1.0)
            assert terminated == (not alive)
            if terminated or truncated:
                break
    finally:
        env.close()
