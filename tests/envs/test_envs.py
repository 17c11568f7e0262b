"""The Gymnasium envs: API, determinism, reward terms, termination, snapshots, bad input."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import bipedbench
from bipedbench.rewards.default import DEFAULT_TERMS
from tests.conftest import BACKEND_NAMES, WALKER_IDS, WALKER_VERSIONS


def rollout(env, actions, seed):
    obs, _ = env.reset(seed=seed)
    out = [obs]
    rewards = []
    for a in actions:
        obs, r, term, trunc, _ = env.step(a)
        out.append(obs)
        rewards.append(r)
        if term or trunc:
            break
    return np.array(out), np.array(rewards)


@pytest.mark.parametrize("env_id", bipedbench.registered_env_ids())
def test_check_env(env_id):
    env = gym.make(env_id).unwrapped
    check_env(env, skip_render_check=True)
    env.close()


@pytest.mark.parametrize("env_id", WALKER_IDS)
def test_seeded_determinism(make_env, env_id):
    actions = np.random.default_rng(0).uniform(-1, 1, (200, 6))
    obs_a, rew_a = rollout(make_env(env_id), actions, seed=3)
    # A second env, and the first one again after other episodes: resets are history-free.
    env_b = make_env(env_id)
    rollout(env_b, actions[::-1], seed=9)
    obs_b, rew_b = rollout(env_b, actions, seed=3)
    np.testing.assert_array_equal(obs_a, obs_b)
    np.testing.assert_array_equal(rew_a, rew_b)
    obs_c, _ = rollout(make_env(env_id), actions, seed=4)
    assert not np.array_equal(obs_a[0], obs_c[0]), "different seeds must give different starts"


@pytest.mark.parametrize("env_id", WALKER_IDS)
def test_reward_terms_sum_to_reward(make_env, env_id):
    env = make_env(env_id)
    env.reset(seed=0)
    rng = np.random.default_rng(1)
    seen_nonzero = dict.fromkeys(DEFAULT_TERMS, False)
    for _ in range(300):
        _, reward, term, trunc, info = env.step(rng.uniform(-1.5, 1.5, 6))
        terms = [info[f"reward_{t}"] for t in DEFAULT_TERMS]
        assert reward == pytest.approx(sum(terms), abs=1e-12)
        for t, v in zip(DEFAULT_TERMS, terms, strict=True):
            seen_nonzero[t] |= v != 0
        if term or trunc:
            env.reset()
    # feet_collision is structurally 0 for the Walker2d (no self-collision).
    assert all(v for t, v in seen_nonzero.items() if t != "feet_collision"), seen_nonzero


@pytest.mark.parametrize("env_id", WALKER_IDS)
def test_zero_torque_walker_falls_and_terminates(make_env, env_id):
    env = make_env(env_id)
    env.reset(seed=0)
    steps, term, trunc = 0, False, False
    while not (term or trunc):
        _obs, _reward, term, trunc, info = env.step(np.zeros(6))
        steps += 1
    assert term and not trunc
    assert steps < 200, "a limp walker must fall within a few seconds"
    assert info["reward_alive"] == -1.0
    state = env.unwrapped.state
    assert state.torso_pos[2] < 0.8 or abs(state.torso_rpy[1]) > 1.0


@pytest.mark.parametrize("env_id", WALKER_IDS)
def test_truncates_at_1000_steps(make_env, env_id, monkeypatch):
    """Stepped to the limit: with the fall rule switched off, step 1000 (and no earlier
    one) is truncated, not terminated."""
    env = make_env(env_id)
    assert env.spec.max_episode_steps == 1000
    monkeypatch.setattr(env.unwrapped.task, "terminated", lambda terms: False)
    env.reset(seed=0)
    for step in range(1, 1001):
        _, _, term, trunc, _ = env.step(np.zeros(6))
        assert not term
        assert trunc == (step == 1000), step


ATLAS_IDS = [bipedbench.env_id("atlas", b) for b in BACKEND_NAMES]


@pytest.mark.parametrize("env_id", WALKER_IDS + ATLAS_IDS)
def test_snapshot_restore_reproduces_next_50_steps(make_env, env_id):
    env = make_env(env_id)
    env.reset(seed=5)
    rng = np.random.default_rng(2)
    for _ in range(30):  # into contact with the floor, so contact caches matter
        env.step(rng.uniform(-0.3, 0.3, 6))
    base = env.unwrapped
    snap = base.snapshot()
    actions = rng.uniform(-1, 1, (50, 6))

    def run():
        return [base.step(a)[:2] for a in actions]

    at_snapshot = base.state.joint_pos.copy()
    first = run()
    after = base.state.joint_pos.copy()
    base.restore(snap)
    second = run()
    for (o1, r1), (o2, r2) in zip(first, second, strict=True):
        np.testing.assert_array_equal(o1, o2)
        assert r1 == r2
    # And the 50 steps moved the robot, so restoring did something: back to the snapshot.
    assert np.abs(after - at_snapshot).max() > 1e-3
    base.restore(snap)
    np.testing.assert_array_equal(base.state.joint_pos, at_snapshot)


def test_a_snapshot_of_another_backend_robot_or_server_is_rejected(make_env):
    walker = {b: make_env(bipedbench.env_id("walker2d", b)).unwrapped for b in BACKEND_NAMES}
    atlas = {b: make_env(bipedbench.env_id("atlas", b)).unwrapped for b in BACKEND_NAMES}
    for env in [*walker.values(), *atlas.values()]:
        env.reset(seed=0)
    snaps = {b: env.snapshot() for b, env in walker.items()}
    with pytest.raises(ValueError, match="cannot restore a pybullet snapshot into mujoco"):
        walker["mujoco"].restore(snaps["pybullet"])
    with pytest.raises(ValueError, match="cannot restore a mujoco snapshot into pybullet"):
        walker["pybullet"].restore(snaps["mujoco"])
    for b in BACKEND_NAMES:
        with pytest.raises(ValueError, match="cannot restore a walker2d snapshot into atlas"):
            atlas[b].restore(snaps[b])
    other = make_env(bipedbench.env_id("walker2d", "pybullet")).unwrapped
    other.reset(seed=0)
    with pytest.raises(ValueError, match="only be restored into the env that took it"):
        other.restore(snaps["pybullet"])


@pytest.mark.parametrize("backend", BACKEND_NAMES)
def test_info_and_spaces_are_the_same_on_every_backend(make_env, backend):
    reference = make_env(WALKER_IDS[0])
    env = make_env(bipedbench.env_id("walker2d", backend))
    assert env.observation_space == reference.observation_space
    assert env.action_space == reference.action_space
    _, info_ref = reference.reset(seed=0)
    _obs, info = env.reset(seed=0)
    assert info.keys() == info_ref.keys()
    _, _, _, _, info = env.step(np.zeros(6))
    assert set(info) == {f"reward_{t}" for t in DEFAULT_TERMS} | {
        "joint_angles",
        "foot_contacts",
        "sim_unstable",
        "x_position",
    }
    assert info["joint_angles"].shape == (6,) and info["foot_contacts"].dtype == bool


@pytest.mark.parametrize("version", WALKER_VERSIONS)
def test_same_seed_gives_the_same_first_observation_on_both_backends(make_env, version):
    # The reset pose comes from core, so the layouts line up entry by entry.
    first = [
        make_env(bipedbench.env_id("walker2d", b, version)).reset(seed=11)[0] for b in BACKEND_NAMES
    ]
    np.testing.assert_allclose(first[0], first[1], atol=1e-6)


# Per observation channel: its motion on PyBullet vs MuJoCo, sum|Δpb − Δmj| / sum(|Δpb| + |Δmj|)
# over 12 ten-step episodes of a constant random action (Δ: change since reset). Equal motion
# gives 0, a sign flip ≈ 1 and a factor-2 scale ≥ 1/3. Measured at this commit: Walker2d ≤ 0.22
# on every channel (v1, v2), Atlas ≤ 0.28 except the left ankle's velocity (0.41): the feet of
# the fused Atlas links make and break contact at different steps on the two simulators.
# Atlas-v2 (the authors' layout: vertical speed in 4, their radial speed in 5): ≤ 0.09 on every
# channel but the height (0.39) and the vertical speed (0.34): its soft contact sinks ≈ 1 mm on
# PyBullet and hardly at all on MuJoCo (Atlas-v2's docstring), and the height moves by
# millimetres in ten steps.
MOVING = [0, 3, 5, 7, *range(8, 20)]  # height, velocities, pitch, joints (not the contacts)
MOVING_WEBOTS = [0, 3, 4, 7, *range(8, 20)]
MOTION_TOLERANCE = {"walker2d": {}, "atlas": {19: 0.5}, "atlas-v2": {0: 0.5, 4: 0.5}}


def _disagreement_in_motion(
    make_env, robot: str, version: str | None
) -> tuple[np.ndarray, np.ndarray]:
    """The disagreement per channel, and what it would be with one backend's sign flipped."""
    num, flipped, den = np.zeros(22), np.zeros(22), np.zeros(22)
    for action_seed in range(6):
        action = np.random.default_rng(action_seed).uniform(-1, 1, 6)
        for reset_seed in (3, 11):
            moved = []
            for backend in BACKEND_NAMES:
                env = make_env(bipedbench.env_id(robot, backend, version))
                first, _ = env.reset(seed=reset_seed)
                moved.append(np.array([env.step(action)[0] for _ in range(10)]) - first)
                env.close()
            num += np.abs(moved[0] - moved[1]).sum(0)
            flipped += np.abs(moved[0] + moved[1]).sum(0)
            den += (np.abs(moved[0]) + np.abs(moved[1])).sum(0)
    return num / np.maximum(den, 1e-12), flipped / np.maximum(den, 1e-12)


@pytest.mark.parametrize(("robot", "version"), [*(("walker2d", v) for v in ("v1", "v2")),
                                                ("atlas", "v1"), ("atlas", "v2")])  # fmt: skip
def test_backends_agree_in_motion(make_env, robot, version):
    """The same actions move every observation entry the same way on both simulators (a
    sign, scale or frame error in one backend's state shows here, not at reset)."""
    disagreement, flipped = _disagreement_in_motion(make_env, robot, version)
    tolerance = MOTION_TOLERANCE.get(f"{robot}-{version}", MOTION_TOLERANCE[robot])
    for ch in MOVING_WEBOTS if (robot, version) == ("atlas", "v2") else MOVING:
        limit = tolerance.get(ch, 0.3)
        assert disagreement[ch] <= limit, f"observation {ch}: {disagreement[ch]:.2f} > {limit}"
        assert flipped[ch] > 0.8, f"observation {ch} hardly moves: the check could not fail"


@pytest.mark.parametrize("env_id", WALKER_IDS)
def test_out_of_range_actions_are_clipped(make_env, env_id):
    env = make_env(env_id)
    env.reset(seed=0)
    big = env.step(np.full(6, 7.0))
    env.reset(seed=0)
    one = env.step(np.ones(6))
    np.testing.assert_array_equal(big[0], one[0])
    assert big[1] == one[1]


@pytest.mark.parametrize("env_id", WALKER_IDS)
@pytest.mark.parametrize(
    ("action", "message"),
    [
        (np.zeros(5), "shape"),
        (np.zeros((2, 6)), "shape"),
        (np.array([0, 0, np.nan, 0, 0, 0]), "finite"),
        (np.array([0, np.inf, 0, 0, 0, 0]), "finite"),
    ],
)
def test_bad_actions_raise_clear_errors(make_env, env_id, action, message):
    env = make_env(env_id)
    env.reset(seed=0)
    with pytest.raises(ValueError, match=message):
        env.step(action)


def test_unknown_names_raise_clear_errors():
    with pytest.raises(ValueError, match=r"unknown backend 'bullet'.*mujoco, pybullet"):
        bipedbench.env_id("walker2d", "bullet")
    with pytest.raises(ValueError, match=r"unknown robot 'hopper'.*walker2d"):
        bipedbench.env_id("hopper", "mujoco")
    with pytest.raises(ValueError, match="unknown backend"):
        bipedbench.BipedEnv(robot="walker2d", backend="isaac")


def test_blown_up_simulation_terminates_without_nan(make_env):
    env = make_env(bipedbench.env_id("walker2d", "mujoco"))
    obs, _ = env.reset(seed=0)
    data = env.unwrapped.backend.physics.data
    data.qvel[:] = np.nan  # what a diverging integrator leaves behind
    obs, reward, term, _trunc, info = env.step(np.zeros(6))
    assert term and info["sim_unstable"]
    assert np.isfinite(obs).all() and reward == -1.0


def test_blown_up_pybullet_simulation_terminates_without_nan(make_env):
    env = make_env(bipedbench.env_id("walker2d", "pybullet"))
    env.reset(seed=0)
    backend = env.unwrapped.backend
    backend.client.resetJointState(backend.body_id, backend.joint_indices[0], 0.0, float("nan"))
    obs, reward, term, _trunc, info = env.step(np.zeros(6))
    assert term and info["sim_unstable"]
    assert np.isfinite(obs).all() and reward == -1.0


@pytest.mark.parametrize("env_id", WALKER_IDS)
def test_feet_contacts_follow_the_feet(make_env, env_id):
    """The Walker2d starts with its feet 4 cm up, lands on both, and reports it: v0 in the
    observation of the same step, v1 and v2 (Roboschool's order) in the next step's."""
    env = make_env(env_id)
    late = env.unwrapped.task.config.contacts_observed_late
    assert late == (not env_id.endswith("-v0"))
    obs, info = env.reset(seed=0)
    assert not info["foot_contacts"].any() and (obs[20:22] == 0).all()
    landed = np.zeros(2, dtype=bool)
    previous = np.zeros(2, dtype=bool)
    for _ in range(25):
        obs, _, term, _, info = env.step(np.zeros(6))
        np.testing.assert_array_equal(obs[20:22], previous if late else info["foot_contacts"])
        previous = info["foot_contacts"]
        landed |= info["foot_contacts"]
        if term:
            break
    assert landed.all()


@pytest.mark.parametrize("env_id", WALKER_IDS)
def test_applied_torques_are_the_clipped_action_times_the_gains(make_env, env_id):
    """Walker2d: τ = clip(a, −1, 1) · (40, 40, 12) N m, read back from each simulator."""
    env = make_env(env_id)
    env.reset(seed=0)
    action = np.array([0.5, -2.0, 0.25, -0.75, 1.5, -1.0])
    env.step(action)
    expected = np.clip(action, -1, 1) * np.array([40.0, 40.0, 12.0] * 2)
    if env.unwrapped.task.config.joint_signs != (1.0,) * 6:
        expected *= np.array(env.unwrapped.task.config.joint_signs)
    np.testing.assert_allclose(env.unwrapped.state.joint_torque, expected, rtol=1e-9)


@pytest.mark.parametrize("backend", BACKEND_NAMES)
def test_friction_is_the_description_s_on_both_simulators(backend):
    """The robot–floor friction each simulator combines equals the description's."""
    for version in WALKER_VERSIONS:
        env = gym.make(bipedbench.env_id("walker2d", backend, version)).unwrapped
        sim, wanted = env.backend, env.robot.friction
        if backend == "mujoco":
            m = sim.physics.model
            floor = m.geom_friction[m.name2id("floor", "geom")][0]
            foot = m.geom_friction[m.name2id("right_foot_geom0", "geom")][0]
            combined = max(floor, foot)  # MuJoCo takes the larger of the two
        else:
            floor = sim.client.getDynamicsInfo(sim.floor_id, -1)[1]
            foot = sim.client.getDynamicsInfo(sim.body_id, sim.foot_links[0])[1]
            combined = floor * foot  # PyBullet multiplies them
        assert combined == pytest.approx(wanted, rel=1e-6), (version, floor, foot)
        env.close()


@pytest.mark.parametrize("version", ["v0", "v2"])
def test_observation_entries_from_a_known_state(version):
    """Each observation entry from a hand-made state (task code only, no simulator):
    height relative to reset, the target angle, 0.3 × velocity in the yaw frame, roll and
    pitch, normalised angles, 0.1 × q̇ clipped to ±5, contacts."""
    import math

    from bipedbench.interface import BipedState

    env = gym.make(bipedbench.env_id("walker2d", "mujoco", version)).unwrapped
    task = env.task
    lo, hi = task.joint_ranges[:, 0], task.joint_ranges[:, 1]
    mid, half = (lo + hi) / 2, (hi - lo) / 2
    sites = np.zeros((len(env.robot.sites), 3))

    def state(pos, rpy, vel, q, qd, contacts) -> BipedState:
        site_pos = sites.copy()
        site_pos[:] = pos  # every progress site at the torso: the position is the torso's
        return BipedState(0.0, np.array(pos, float), np.array(rpy, float), np.array(vel, float),
                          np.array(q, float), np.array(qd, float), np.zeros(6),
                          np.array(contacts), np.zeros(2, bool), site_pos)  # fmt: skip

    task.reset(state([0.0, 0.0, 1.25], [0, 0, 0], [0, 0, 0], mid, np.zeros(6), [False, False]))
    norm = np.array([0.5, -0.5, 0.25, -1.0, 1.0, 0.0])
    qd = np.array([10.0, -20.0, 30.0, -60.0, 70.0, 0.0])
    s = state([1.0, 0.5, 1.4], [0.1, -0.2, 0.3], [1.0, 2.0, 3.0], mid + norm * half, qd,
              [True, False])  # fmt: skip
    obs = task.observation(s)
    yaw = 0.3
    angle = math.atan2(-0.5, task.config.target_distance - 1.0) - yaw
    c, s_ = math.cos(yaw), math.sin(yaw)
    forward, side = 0.3 * (c * 1.0 + s_ * 2.0), 0.3 * (-s_ * 1.0 + c * 2.0)
    expected = [0.15, math.sin(angle), math.cos(angle), forward, side, 0.9, 0.1, -0.2]
    np.testing.assert_allclose(obs[:8], expected, atol=1e-6)
    signs = np.asarray(task.config.joint_signs)
    np.testing.assert_allclose(obs[8:20:2], norm * signs, atol=1e-6)
    np.testing.assert_allclose(obs[9:20:2], np.clip(0.1 * qd * signs, -5, 5), atol=1e-6)
    assert obs[9 + 2 * 3] == -5.0 and obs[9 + 2 * 4] == 5.0  # clipped
    late = task.config.contacts_observed_late
    assert obs[20:22].tolist() == ([0.0, 0.0] if late else [1.0, 0.0])
    env.close()
