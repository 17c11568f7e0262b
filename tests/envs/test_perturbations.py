"""Perturbations change what they should, read back from each simulator, and nothing else."""

from __future__ import annotations

import itertools
import math
import re

import gymnasium as gym
import mujoco
import numpy as np
import pytest

import bipedbench  # noqa: F401
from bipedbench.envs.perturbations import Perturbation
from tests.conftest import BACKEND_NAMES

WALKER = {b: f"bipedbench/Walker2d-{b}-v2" for b in BACKEND_NAMES}


def make(backend: str, **perturbation) -> gym.Env:
    return gym.make(WALKER[backend], perturbation=perturbation or None).unwrapped


def rollout(env, actions, seed=0):
    obs, _ = env.reset(seed=seed)
    out = [obs]
    for a in actions:
        obs, _, term, _, _ = env.step(a)
        out.append(obs)
        if term:
            break
    return np.array(out)


@pytest.mark.parametrize("backend", BACKEND_NAMES)
def test_no_perturbation_is_the_plain_env_exactly(backend):
    actions = np.random.default_rng(0).uniform(-1, 1, (60, 6))
    plain = rollout(gym.make(WALKER[backend]).unwrapped, actions)
    same = rollout(make(backend, mass_scale=1.0, obs_noise=0.0), actions)
    np.testing.assert_array_equal(plain, same)


@pytest.mark.parametrize("backend", BACKEND_NAMES)
def test_mass_scales_change_total_mass_by_exactly_that_factor(backend):
    base = make(backend).backend.model_figures()
    heavier = make(backend, mass_scale=1.3).backend.model_figures()
    assert heavier.total_mass == pytest.approx(1.3 * base.total_mass, rel=1e-9)
    torso = make(backend, torso_mass_scale=2.0).backend.model_figures()
    assert torso.bodies["torso"].mass == pytest.approx(2.0 * base.bodies["torso"].mass)
    assert torso.bodies["right_thigh"].mass == pytest.approx(base.bodies["right_thigh"].mass)
    np.testing.assert_allclose(
        heavier.bodies["torso"].principal_inertia, 1.3 * base.bodies["torso"].principal_inertia
    )


@pytest.mark.parametrize("version", ["v0", "v1"])
def test_atlas_builds_on_pybullet_under_every_mass_scale_of_the_standard_suite(version):
    """Regression: PyBullet refused Atlas' URDF (valid XML, one line per link) once a mass
    scale had changed its numbers, so the robustness suite died on its first PyBullet cell."""
    from bipedbench.experiments.robustness import STANDARD

    env_id = f"bipedbench/Atlas-pybullet-{version}"
    base = gym.make(env_id).unwrapped.backend.model_figures()
    for name in ("mass_scale", "torso_mass_scale"):
        for level in STANDARD[name]:
            env = gym.make(env_id, perturbation={name: level}).unwrapped
            figures = env.backend.model_figures()
            env.close()
            expected = base.bodies["pelvis"].mass * level
            if name == "mass_scale":
                assert figures.total_mass == pytest.approx(level * base.total_mass, rel=1e-9)
            assert figures.bodies["pelvis"].mass == pytest.approx(expected, rel=1e-9)


@pytest.mark.parametrize("backend", BACKEND_NAMES)
def test_friction_motor_and_damping_scales_read_back(backend):
    env = make(backend, friction_scale=0.5, motor_scale=0.7)
    assert env.robot.friction == pytest.approx(0.5 * 0.64)
    sim = env.backend
    if backend == "mujoco":
        m = sim.physics.model
        floor = m.geom_friction[m.name2id("floor", "geom")][0]
        foot = m.geom_friction[m.name2id("right_foot_geom0", "geom")][0]
        assert max(floor, foot) == pytest.approx(0.32)
    else:
        floor = sim.client.getDynamicsInfo(sim.floor_id, -1)[1]
        foot = sim.client.getDynamicsInfo(sim.body_id, sim.foot_links[0])[1]
        assert floor * foot == pytest.approx(0.32, rel=1e-6)
    env.reset(seed=0)
    env.step(np.ones(6))
    np.testing.assert_allclose(env.state.joint_torque, 0.7 * np.array([40, 40, 12] * 2), rtol=1e-9)
    # Walker2d v1 has no joint damping (Roboschool's): scaling it is an error; v0 has 0.1.
    with pytest.raises(ValueError, match="damping_scale does nothing on walker2d"):
        make(backend, damping_scale=3.0)
    v0 = gym.make(f"bipedbench/Walker2d-{backend}-v0", perturbation={"damping_scale": 3.0})
    assert v0.unwrapped.robot.joint("right_knee").damping == pytest.approx(0.3)
    if backend == "mujoco":
        m = v0.unwrapped.backend.physics.model
        assert m.dof_damping[m.jnt_dofadr[m.name2id("right_knee", "joint")]] == pytest.approx(0.3)
    else:
        b = v0.unwrapped.backend
        assert b.client.getJointInfo(b.body_id, b.joint_indices[1])[6] == pytest.approx(0.3)


@pytest.mark.parametrize("backend", BACKEND_NAMES)
def test_slope_tilts_gravity_by_the_angle(backend):
    env = make(backend, slope_deg=5.0)
    if backend == "mujoco":
        g = np.array(env.backend.physics.model.opt.gravity)
    else:
        params = env.backend.client.getPhysicsEngineParameters()
        g = np.array([params[f"gravityAcceleration{a}"] for a in "XYZ"])
    angle = math.radians(5.0)
    np.testing.assert_allclose(g, [-9.8 * math.sin(angle), 0, -9.8 * math.cos(angle)], atol=1e-9)
    # Uphill: a resting robot is pulled back, against +x, from the first step on.
    env.reset(seed=0)
    for _ in range(3):
        env.step(np.zeros(6))
    assert env.state.torso_lin_vel[0] < -0.01


@pytest.mark.parametrize("backend", BACKEND_NAMES)
def test_latency_delays_every_action_by_exactly_k_steps(backend):
    actions = np.random.default_rng(1).uniform(-1, 1, (40, 6))
    for k in (1, 3):
        late = rollout(make(backend, action_latency=k), actions)
        shifted = rollout(make(backend), np.vstack([np.zeros((k, 6)), actions])[: len(actions)])
        np.testing.assert_array_equal(late, shifted)


@pytest.mark.parametrize("backend", BACKEND_NAMES)
def test_observation_and_action_noise_are_seeded_and_sized(backend):
    actions = np.zeros((30, 6))
    clean = rollout(make(backend), actions)
    noisy = rollout(make(backend, obs_noise=0.05), actions)
    again = rollout(make(backend, obs_noise=0.05), actions)
    np.testing.assert_array_equal(noisy, again)
    n = min(len(clean), len(noisy))
    # The first observation comes from reset (no noise); later ones carry σ = 0.05 (the
    # dynamics are the same: observation noise does not reach the simulator).
    diff = (noisy[1:n] - clean[1:n])[:, :20]
    assert np.std(diff) == pytest.approx(0.05, rel=0.25)
    acted = rollout(make(backend, action_noise=0.3), actions)
    assert not np.array_equal(acted[:n], clean[: len(acted)][:n])


def _momentum_x(env) -> float:
    b = env.backend
    if env.backend_name == "mujoco":
        model, data = b.physics.model.ptr, b.physics.data.ptr
        torso = b.physics.model.name2id(b.robot.root.name, "body")
        mujoco.mj_subtreeVel(model, data)
        return float(data.subtree_linvel[torso][0] * model.body_subtreemass[torso])
    total = 0.0
    for link in b.link_indices.values():
        state = b.client.getLinkState(
            b.body_id, link, computeLinkVelocity=1, computeForwardKinematics=1
        )
        total += b.client.getDynamicsInfo(b.body_id, link)[0] * state[6][0]
    return total


@pytest.mark.parametrize("backend", BACKEND_NAMES)
def test_a_push_adds_its_impulse_to_the_robots_forward_momentum(backend):
    """In the air (the first step, no contact yet) a push of J N s along +x changes the
    robot's forward momentum by J, compared with the same step unpushed."""
    momenta = {}
    for impulse in (0.0, 10.0, -10.0):
        env = make(backend, push_impulse=impulse, push_steps=(1,))
        env.reset(seed=0)
        env.step(np.zeros(6))
        assert not env.state.foot_contact.any()
        momenta[impulse] = _momentum_x(env)
    assert momenta[10.0] - momenta[0.0] == pytest.approx(10.0, rel=0.03)
    assert momenta[-10.0] - momenta[0.0] == pytest.approx(-10.0, rel=0.03)


def test_a_strong_push_gains_momentum_error_from_the_time_step_not_from_the_push():
    """A pure +x push of 30 N s sets the torso spinning at ≈ 17 rad/s; MuJoCo's semi-implicit
    Euler step at the env's 4.1 ms then does not conserve the robot's linear momentum (≈ 25 N s
    along x and ≈ −31 N s along z one control step later). The error is the integrator's: it
    shrinks with the time step, to the exact impulse and no vertical momentum."""
    from bipedbench.experiments.robustness import mujoco_push_momentum as mujoco_momentum

    coarse, fine = mujoco_momentum(30.0, 1), mujoco_momentum(30.0, 100)
    assert abs(coarse[0] - 30.0) > 3.0 and abs(coarse[1]) > 20.0
    assert fine[0] == pytest.approx(30.0, rel=0.005) and abs(fine[1]) < 0.5
    assert abs(mujoco_momentum(30.0, 10)[1]) < abs(coarse[1]) / 5


def test_bad_perturbations_are_clear_errors():
    with pytest.raises(ValueError, match="unknown perturbation field"):
        gym.make(WALKER["mujoco"], perturbation={"gravity": 2})
    with pytest.raises(ValueError, match=re.escape("mass_scale must be in (0, 100.0]")):
        Perturbation(mass_scale=0.0)
    with pytest.raises(ValueError, match="action_latency must be 0…10"):
        Perturbation(action_latency=-1)
    with pytest.raises(ValueError, match="push_steps are 1-based"):
        Perturbation(push_impulse=5.0, push_steps=(0,))
    assert Perturbation.from_value({"mass_scale": 1.2}).to_dict() == {"mass_scale": 1.2}


@pytest.mark.parametrize("backend", BACKEND_NAMES)
def test_friction_scale_changes_how_far_the_feet_slide(backend):
    """On a 20° downhill (zero action, the same seeded start) the feet slide downhill less
    the higher the friction: strictly less at each of 0.25, 0.5, 1, 1.5 × friction."""
    travel = []
    for scale in (0.25, 0.5, 1.0, 1.5):
        env = make(backend, friction_scale=scale, slope_deg=-20.0)
        env.reset(seed=0)
        feet = env.robot.site_index(("right_foot_com", "left_foot_com"))
        xs = []
        for _ in range(20):
            env.step(np.zeros(6))
            xs.append(env.state.site_pos[feet, 0].copy())
        travel.append(float(np.mean(xs[-1] - xs[5])))  # after landing, along the slope
    assert all(a > b for a, b in itertools.pairwise(travel)), travel
    assert travel[0] > 0.02 and travel[0] > 5 * max(travel[-1], 0.002), travel


BAD_PERTURBATIONS = {
    "push_impulse NaN": ({"push_impulse": float("nan"), "push_steps": [200]}, "must be finite"),
    "push_impulse inf": ({"push_impulse": float("inf"), "push_steps": [200]}, "must be finite"),
    "mass_scale inf": ({"mass_scale": float("inf")}, "mass_scale must be finite"),
    "obs_noise inf": ({"obs_noise": float("inf")}, "obs_noise must be finite"),
    "push without steps": ({"push_impulse": 30.0}, "push_impulse needs push_steps"),
    "latency 1.5": ({"action_latency": 1.5}, "action_latency must be a whole number"),
    "push_steps 200": ({"push_impulse": 5.0, "push_steps": 200}, "push_steps must be a list"),
    "push_steps 2.5": ({"push_impulse": 5.0, "push_steps": [2.5]}, "push_steps must be a whole"),
    "mass_scale '1.1'": ({"mass_scale": "1.1"}, "mass_scale must be a number, got '1.1'"),
    "mass_scale True": ({"mass_scale": True}, "mass_scale must be a number"),
    "mass_scale 1e6": ({"mass_scale": 1e6}, "mass_scale must be in (0, 100.0]"),
}


@pytest.mark.parametrize("case", BAD_PERTURBATIONS)
def test_the_validator_rejects_each_bad_value_in_one_line(case):
    value, message = BAD_PERTURBATIONS[case]
    with pytest.raises(ValueError, match=re.escape(message)):
        gym.make("bipedbench/Walker2d-mujoco-v2", perturbation=value)


@pytest.mark.parametrize(
    ("toml", "message"),
    [
        ("push = [nan]", "push_impulse must be finite"),
        ("mass_scale = [inf]", "mass_scale must be finite"),
        ("action_latency = [1.5]", "action_latency must be a whole number"),
        ("obs_noise = ['0.1']", "is not a number"),
    ],
)
def test_toml_suites_go_through_the_same_validator(tmp_path, toml, message):
    from bipedbench.experiments.robustness import load_suite

    path = tmp_path / "suite.toml"
    path.write_text(f"[perturbations]\n{toml}\n")
    with pytest.raises(ValueError, match=re.escape(message)):
        load_suite(str(path))


def test_whole_float_latency_is_accepted_and_the_reset_observation_is_noise_free():
    assert Perturbation(action_latency=2.0).action_latency == 2
    clean = gym.make("bipedbench/Walker2d-mujoco-v2")
    noisy = gym.make("bipedbench/Walker2d-mujoco-v2", perturbation={"obs_noise": 0.5})
    obs, _ = clean.reset(seed=3)
    noisy_obs, _ = noisy.reset(seed=3)
    np.testing.assert_array_equal(obs, noisy_obs)  # documented: noise starts at the first step
    a = np.zeros(6, np.float32)
    assert not np.array_equal(clean.step(a)[0], noisy.step(a)[0])
