"""The boom-constrained Atlas (issue 3) on both backends, with real simulators.

``check_env`` runs for every registered id, Atlas included, in ``test_envs.py``; the
generic per-body figure comparison in ``test_model_parity.py``. Here: what is specific to
the Atlas — the boom, the PD hold, falling, per-foot contacts, and the fused links that
PyBullet simulates against MuJoCo's unfused bodies.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import bipedbench
from bipedbench.backends import make_backend
from bipedbench.geometry import quat_to_matrix
from bipedbench.rewards.default import DEFAULT_TERMS
from bipedbench.robots.atlas import ATLAS, ATLAS_TASK
from tests.conftest import BACKEND_NAMES

ATLAS_IDS = [bipedbench.env_id("atlas", b, "v0") for b in BACKEND_NAMES]  # v1: test_atlas_v1.py


def _random_rollout(env, seed: int, steps: int) -> tuple[np.ndarray, np.ndarray]:
    obs, _ = env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    out, rewards = [obs], []
    for _ in range(steps):
        obs, r, term, trunc, _ = env.step(rng.uniform(-1, 1, 6))
        out.append(obs)
        rewards.append(r)
        if term or trunc:
            break
    return np.array(out), np.array(rewards)


def _hold(env, steps: int, seed: int = 0) -> tuple[int, np.ndarray]:
    """Holds the reset pose (the first observation's joint angles as the action)."""
    obs, _ = env.reset(seed=seed)
    target = obs[8:20:2].copy()
    for i in range(steps):
        _, _, term, trunc, _ = env.step(target)
        if term or trunc:
            return i + 1, target
    return steps, target


@pytest.mark.parametrize("env_id", ATLAS_IDS)
def test_seeded_determinism(make_env, env_id):
    obs_a, rew_a = _random_rollout(make_env(env_id), seed=3, steps=150)
    env_b = make_env(env_id)
    _random_rollout(env_b, seed=8, steps=50)  # other history first: resets are history-free
    obs_b, rew_b = _random_rollout(env_b, seed=3, steps=150)
    np.testing.assert_array_equal(obs_a, obs_b)
    np.testing.assert_array_equal(rew_a, rew_b)
    obs_c, _ = _random_rollout(make_env(env_id), seed=4, steps=1)
    assert not np.array_equal(obs_a[0], obs_c[0]), "different seeds must give different starts"


@pytest.mark.parametrize("env_id", ATLAS_IDS)
def test_reward_terms_sum_to_reward_and_boom_holds(make_env, env_id):
    """Random actions: the terms add up, and the pelvis never leaves the sagittal plane."""
    env = make_env(env_id)
    env.reset(seed=0)
    rng = np.random.default_rng(1)
    seen_nonzero = dict.fromkeys(DEFAULT_TERMS, False)
    off_plane = 0.0
    for _ in range(400):
        _, reward, term, trunc, info = env.step(rng.uniform(-1, 1, 6))
        terms = [info[f"reward_{t}"] for t in DEFAULT_TERMS]
        assert reward == pytest.approx(sum(terms), abs=1e-12)
        for t, v in zip(DEFAULT_TERMS, terms, strict=True):
            seen_nonzero[t] |= v != 0
        state = env.unwrapped.state
        roll, _, yaw = state.torso_rpy
        off_plane = max(off_plane, abs(state.torso_pos[1]), abs(roll), abs(yaw))
        assert not info["sim_unstable"]
        if term or trunc:
            env.reset()
    # PyBullet keeps positions in float32-accurate transforms: ~1e-10 m.
    assert off_plane < 1e-6
    assert info["reward_joints_at_limit"] in {-0.2 * n for n in range(7)}
    assert all(seen_nonzero[t] for t in ("alive", "progress", "electricity", "joints_at_limit"))


@pytest.mark.parametrize("env_id", ATLAS_IDS)
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_holding_the_reset_pose_stands_for_2_s(make_env, env_id, seed):
    env = make_env(env_id)
    steps, _ = _hold(env, 500, seed)
    assert steps == 500, "the PD hold of the reset pose must stand for 2 s"
    state = env.unwrapped.state
    assert state.torso_pos[2] > 0.9
    assert abs(state.torso_rpy[1]) < 0.1
    assert state.foot_contact.all()


@pytest.mark.parametrize("env_id", ATLAS_IDS)
def test_feedback_action_is_the_current_pose(make_env, env_id):
    """obs[8:20:2] as the action targets exactly the current angles: no jump."""
    env = make_env(env_id)
    _, target = _hold(env, 50)
    obs = env.step(target)[0]
    task = env.unwrapped.task
    state = env.unwrapped.state
    np.testing.assert_allclose(task.action_to_joint_target(obs[8:20:2]), state.joint_pos, atol=1e-6)
    for _ in range(5):
        q = env.unwrapped.state.joint_pos.copy()
        obs = env.step(obs[8:20:2])[0]
        assert np.abs(env.unwrapped.state.joint_pos - q).max() < 0.01


@pytest.mark.parametrize("env_id", ATLAS_IDS)
@pytest.mark.parametrize("policy", ["mid_range_targets", "random"])
def test_it_falls_and_terminates(make_env, env_id, policy):
    env = make_env(env_id)
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    term = trunc = False
    steps = 0
    while not (term or trunc):
        # Action 0 = the middle of every range: hips at 45°, knees at 75°, far from standing.
        action = np.zeros(6) if policy == "mid_range_targets" else rng.uniform(-1, 1, 6)
        _, _, term, trunc, info = env.step(action)
        steps += 1
    assert term and not trunc and steps < 1000
    assert info["reward_alive"] == -1.0
    state = env.unwrapped.state
    assert state.torso_pos[2] < ATLAS_TASK.reward.alive_height or abs(state.torso_rpy[1]) >= 1.0


@pytest.mark.parametrize("env_id", ATLAS_IDS)
def test_feet_contacts_are_reported_per_foot(make_env, env_id):
    env = make_env(env_id)
    _, target = _hold(env, 50)
    assert env.unwrapped.state.foot_contact.tolist() == [True, True]
    for knee, lifted in ((1, [False, True]), (4, [True, False])):
        _, target = _hold(env, 50)
        action = target.copy()
        action[knee] = 0.0  # bend that knee to 75°: its foot leaves the floor
        for _ in range(20):
            _, _, term, _, info = env.step(action)
            assert not term
        assert info["foot_contacts"].tolist() == lifted


@pytest.fixture(scope="module")
def backends():
    sims = {b: make_backend(b, ATLAS) for b in BACKEND_NAMES}
    yield sims
    for sim in sims.values():
        sim.close()


def test_model_figures_are_the_urdf_s(backends):
    fig = backends["mujoco"].model_figures()
    assert fig.total_mass == pytest.approx(182.41684, abs=1e-6)
    assert fig.bodies["utorso"].mass == pytest.approx(84.409)
    assert fig.bodies["pelvis"].mass == pytest.approx(9.509)
    for side in ("l", "r"):
        assert np.degrees(fig.joint_ranges[f"{side}_leg_hpy"]) == pytest.approx((-25, 115))
        assert np.degrees(fig.joint_ranges[f"{side}_leg_kny"]) == pytest.approx((0, 150))
        assert np.degrees(fig.joint_ranges[f"{side}_leg_aky"]) == pytest.approx((-45, 45))
        anchors = {j: fig.joint_anchors[f"{side}_leg_{j}"] for j in ("hpy", "kny", "aky")}
        # URDF origins: hip 0.066 below the pelvis, knee 0.374 below, ankle 0.422 below.
        assert anchors["hpy"][2] - anchors["kny"][2] == pytest.approx(0.374)
        assert anchors["kny"][2] - anchors["aky"][2] == pytest.approx(0.422)
        assert anchors["hpy"][0] - anchors["kny"][0] == pytest.approx(0.05)
    assert [a.effort for a in ATLAS.actuators] == [840.0, 890.0, 92.0] * 2


def test_pybullet_fused_links_equal_mujoco_s_bodies(backends):
    """PyBullet simulates the locked bodies fused into 7 links; each link's mass, centre
    of mass and principal inertia, as PyBullet holds them, equal those of MuJoCo's
    unfused bodies combined."""
    links = backends["pybullet"].link_figures().figures
    mj = backends["mujoco"]
    model, data = mj.physics.model.ptr, mj.physics.data.ptr
    mj.reset(np.zeros(6))
    assert len(links.bodies) == 7
    for link, held in links.bodies.items():
        members = [b.name for b in ATLAS.bodies if ATLAS.rigid_link(b.name) == link]
        ids = [model.body(n).id for n in members]
        mass = float(model.body_mass[ids].sum())
        com = (model.body_mass[ids, None] * data.xipos[ids]).sum(axis=0) / mass
        tensor = np.zeros((3, 3))
        for i in ids:
            rot = data.ximat[i].reshape(3, 3)
            d = data.xipos[i] - com
            tensor += rot @ np.diag(model.body_inertia[i]) @ rot.T
            tensor += model.body_mass[i] * (d @ d * np.eye(3) - np.outer(d, d))
        assert held.mass == pytest.approx(mass, rel=1e-9), link
        np.testing.assert_allclose(held.com, com, atol=1e-6, err_msg=link)
        np.testing.assert_allclose(
            held.principal_inertia, np.sort(np.linalg.eigvalsh(tensor)), rtol=1e-5, err_msg=link
        )


def test_link_poses_agree_across_backends(backends):
    """Every description body (fused or not) sits at the same place on both backends."""
    pose = np.array([0.6, 1.1, -0.4, -0.2, 0.3, 0.5])
    poses = {}
    for name, sim in backends.items():
        sim.reset(pose)
        poses[name] = sim.link_poses()
    assert poses["mujoco"].keys() == poses["pybullet"].keys() == {b.name for b in ATLAS.bodies}
    for body, (pos, quat) in poses["mujoco"].items():
        pb_pos, pb_quat = poses["pybullet"][body]
        np.testing.assert_allclose(pb_pos, pos, atol=1e-6, err_msg=body)
        np.testing.assert_allclose(
            quat_to_matrix(pb_quat), quat_to_matrix(quat), atol=1e-6, err_msg=body
        )
    # The arms hang down (shx ∓1.3 rad), not out sideways.
    for side in ("l", "r"):
        hand, clav = poses["mujoco"][f"{side}_hand"][0], poses["mujoco"][f"{side}_clav"][0]
        assert clav[2] - hand[2] > 0.4
        assert abs(hand[1]) < 0.55  # in T-pose ≈ 0.95


def test_reset_pose_stands_flat_above_the_floor(backends):
    """The reset pose puts both soles level, a few millimetres above the floor, and the
    centre of mass above the ankles (so the PD hold can balance it)."""
    sim = backends["mujoco"]
    sim.reset(np.asarray(ATLAS_TASK.reset_joint_pos))
    model, data = sim.physics.model.ptr, sim.physics.data.ptr
    for foot in ATLAS.feet:
        body = model.body(foot).id
        rot = data.xmat[body].reshape(3, 3)
        assert math.degrees(math.asin(abs(rot[2, 0]))) < 0.1, "sole level"
        geoms = [g for g in range(model.ngeom) if model.geom_bodyid[g] == body]
        bottom = min(data.geom_xpos[g][2] - model.geom_size[g][2] for g in geoms)
        assert 0.0 < bottom < 0.005
    com = data.subtree_com[model.body(ATLAS.root.name).id]
    ankle = data.xanchor[model.joint("r_leg_aky").id]
    assert abs(com[0] - ankle[0]) < 0.03


def test_fusing_the_locked_bodies_changes_no_dynamics():
    """MuJoCo built from the fused description has the same mass matrix, gravity forces
    and world collision geometry as MuJoCo built from the 31 bodies."""
    import mujoco

    from bipedbench.backends.mujoco_backend import MujocoBackend
    from bipedbench.robots.description import fuse_locked_bodies

    fused = fuse_locked_bodies(ATLAS).robot
    sims = [MujocoBackend(ATLAS), MujocoBackend(fused)]
    pose = np.array([0.6, 1.1, -0.4, -0.2, 0.3, 0.5])
    out = []
    for sim in sims:
        sim.reset(pose)
        model, data = sim.physics.model.ptr, sim.physics.data.ptr
        mass_matrix = np.zeros((model.nv, model.nv))
        mujoco.mj_fullM(model, data, mass_matrix)
        geoms = [
            (
                ATLAS.rigid_link(model.body(model.geom_bodyid[g]).name),
                int(model.geom_type[g]),
                tuple(np.round(model.geom_size[g], 9)),
                data.geom_xpos[g].copy(),
                data.geom_xmat[g].copy(),
            )
            for g in range(1, model.ngeom)  # 0 is the floor
        ]
        out.append((mass_matrix, data.qfrc_bias.copy(), geoms))
        sim.close()
    (m_a, bias_a, geoms_a), (m_b, bias_b, geoms_b) = out
    np.testing.assert_allclose(m_b, m_a, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(bias_b, bias_a, rtol=1e-9, atol=1e-9)
    assert len(geoms_a) == len(geoms_b) == sum(len(b.geoms) for b in ATLAS.bodies)
    for link, kind, size, pos, mat in geoms_a:
        twins = [g for g in geoms_b if g[:3] == (link, kind, size)]
        nearest = min(twins, key=lambda g: float(np.abs(g[3] - pos).max()))
        np.testing.assert_allclose(nearest[3], pos, atol=1e-9, err_msg=link)
        if kind != mujoco.mjtGeom.mjGEOM_SPHERE:  # a sphere's orientation is immaterial
            np.testing.assert_allclose(nearest[4], mat, atol=1e-9, err_msg=link)


@pytest.mark.parametrize("backend", BACKEND_NAMES)
def test_applied_torques_follow_the_pd_law_and_effort_limits(backend):
    """τ = clip(kp (target − q) − kd q̇, ±effort), target = mid + a · half, read back from each
    simulator. One physics step per control step, so the state before a step is the one the
    PD law sees; random actions saturate some joints and leave others inside the limits."""
    import dataclasses

    robot = dataclasses.replace(ATLAS, control_dt=ATLAS.physics_dt, substeps=1)
    kp, kd, effort = (
        np.array([getattr(a, k) for a in ATLAS.actuators]) for k in ("kp", "kd", "effort")
    )
    mid, half = robot.joint_range_scale()
    sim = make_backend(backend, robot)
    try:
        state = sim.reset(mid.copy())
        rng = np.random.default_rng(0)
        saturated = inside = 0
        for k in range(30):
            q, qd = state.joint_pos.copy(), state.joint_vel.copy()
            action = rng.uniform(-0.05, 0.05, 6) if k % 2 else rng.uniform(-1, 1, 6)
            state = sim.step(action)
            law = kp * (mid + action * half - q) - kd * qd
            np.testing.assert_allclose(state.joint_torque, np.clip(law, -effort, effort), atol=1e-9)
            saturated += int((np.abs(law) > effort).sum())
            inside += int((np.abs(law) < effort).sum())
        assert saturated > 50 and inside > 50, (saturated, inside)
    finally:
        sim.close()


@pytest.mark.parametrize("env_id", ["bipedbench/Atlas-mujoco-v0", "bipedbench/Atlas-pybullet-v0"])
def test_the_built_in_hold_policy_holds_the_reset_pose(make_env, env_id):
    """`bipedbench rollout --policy hold`: constant targets at the pose the episode starts
    in, which stand (the current-angle feedback it once was sinks and falls at ≈ 1.5 s)."""
    from bipedbench.rollouts.rollout import make_policy

    env = make_env(env_id)
    policy = make_policy("hold")
    policy.reset()
    obs, _ = env.reset(seed=0)
    first = obs[8:20:2].copy()
    for t in range(500):
        action = policy(obs)
        np.testing.assert_array_equal(action, first)
        obs, _, terminated, _, _ = env.step(action)
        assert not terminated, f"fell at step {t}"
