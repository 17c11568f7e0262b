"""Atlas-v2: the authors' Webots robot, read back from each simulator.

What the world file says (``tools/reference/atlas_change_foot.robot.json``, a copy of the
authors' ``atlas_change_foot.wbt`` robot node): 65.95 kg without arms, a 1 g, 1 kg m²
placeholder on every one of its 17 ODE bodies, the changed foot (sole 0.089 m below the ankle),
damping 0.1 and no hard stops, Webots' default contact (friction 1, bounce 0.5, soft ERP 0.2 /
CFM 0.001 at 4 ms), v1's servos. Each test reads the number from the simulator, not from the
description, and compares it with the world's.
"""

from __future__ import annotations

import importlib.util
import math
import re
import subprocess
import sys
from pathlib import Path

import mujoco
import numpy as np
import pytest

from bipedbench.backends import make_backend
from bipedbench.envs import BipedEnv
from bipedbench.robots.atlas_v2 import ATLAS_V2, OBS_NORM, atlas_v2
from bipedbench.robots.description import combine_inertials
from tests.conftest import BACKEND_NAMES

ROOT = Path(__file__).resolve().parents[2]
PITCH = ("boom_pitch", *ATLAS_V2.sagittal_joints)
#: The world's masses (the reference README): pelvis + root 14.2539, torso 20.957 (+ neck
#: placeholder), each leg 15.3706; in all 65.9531 kg.
WORLD_MASS = 65.9531


def _backend(name: str):
    model = atlas_v2()
    sim = make_backend(name, model.description, model.sim_settings)
    sim.reset(np.zeros(6))
    return sim


def _mass_matrix_diagonal(sim) -> dict[str, float]:
    """The joint-space mass matrix's diagonal at q = 0 for the boom pitch and the six leg
    joints, as the simulator computes it."""
    if sim.name == "mujoco":
        m, d = sim.physics.model.ptr, sim.physics.data.ptr
        full = np.zeros((m.nv, m.nv))
        mujoco.mj_fullM(m, d, full)
        dof = {n: m.jnt_dofadr[sim.physics.model.name2id(n, "joint")] for n in PITCH}
        return {n: float(full[i, i]) for n, i in dof.items()}
    p, body = sim.client, sim.body_id
    movable = [j for j in range(p.getNumJoints(body)) if p.getJointInfo(body, j)[2] != 4]
    q = [p.getJointState(body, j)[0] for j in movable]
    full = np.array(p.calculateMassMatrix(body, q))
    index = {p.getJointInfo(body, j)[1].decode(): k for k, j in enumerate(movable)}
    return {n: float(full[index[n], index[n]]) for n in PITCH}


def _expected_about_joint(joint: str | None) -> float:
    """The world's inertia (placeholders merged) of everything below ``joint`` (the whole
    robot for ``None``) about that joint's axis at q = 0, from the generated bodies."""
    frames = {}
    for body in ATLAS_V2.bodies:
        pos = np.asarray(body.pos, float)
        frames[body.name] = pos if body.parent is None else frames[body.parent] + pos
    start = ATLAS_V2.root.name if joint is None else ATLAS_V2.joint_body(joint).name
    below = {start}
    for body in ATLAS_V2.bodies:
        if body.parent in below:
            below.add(body.name)
    # every body frame here is unrotated at q = 0 (the generator dropped the saved turns)
    parts = [(b.inertial, frames[b.name] - frames[start], (1.0, 0.0, 0.0, 0.0))
             for b in ATLAS_V2.bodies if b.name in below]  # fmt: skip
    total = combine_inertials(parts)
    com = np.asarray(total.com)
    return total.inertia[1] + total.mass * (com[0] ** 2 + com[2] ** 2)


def test_the_generator_reproduces_the_committed_bodies():
    """Every number of the body traces to the world file: the committed block is what
    ``tools/gen_atlas_v2.py`` writes from its copy (then ``ruff format``)."""
    spec = importlib.util.spec_from_file_location(
        "gen_atlas_v2", ROOT / "tools" / "gen_atlas_v2.py"
    )
    gen = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(gen)
    text = gen.TARGET.read_text()
    pattern = re.compile(re.escape(gen.BEGIN) + ".*?" + re.escape(gen.END), re.S)
    fresh = pattern.sub(lambda _: gen.generate(gen.SOURCE), text)
    formatted = subprocess.run(
        [sys.executable, "-m", "ruff", "format", "--stdin-filename", str(gen.TARGET), "-"],
        input=fresh, capture_output=True, text=True, check=True, cwd=ROOT,
    ).stdout  # fmt: skip
    assert formatted == text


@pytest.mark.parametrize("backend", BACKEND_NAMES)
def test_the_total_mass_is_the_world_s(backend):
    sim = _backend(backend)
    try:
        assert sim.model_figures().total_mass == pytest.approx(WORLD_MASS, abs=1e-4)
    finally:
        sim.close()


@pytest.mark.parametrize("backend", BACKEND_NAMES)
def test_the_pitch_inertias_carry_webots_placeholders(backend):
    """The simulator's mass matrix at q = 0: the whole robot about the boom's pitch hinge and
    each leg below its hip, knee and ankle, as the world's solids and placeholders make them.
    The placeholders dominate below the knee (the real foot: 0.0035 kg m²)."""
    sim = _backend(backend)
    try:
        diagonal = _mass_matrix_diagonal(sim)
    finally:
        sim.close()
    for joint in PITCH:
        expected = _expected_about_joint(None if joint == "boom_pitch" else joint)
        assert diagonal[joint] == pytest.approx(expected, rel=1e-6), joint
    assert diagonal["r_leg_aky"] == pytest.approx(2.019, abs=1e-3)  # talus + foot: 2 placeholders
    assert diagonal["r_leg_kny"] == pytest.approx(3.777, abs=1e-3)
    assert diagonal["r_leg_hpy"] == pytest.approx(7.624, abs=1e-3)
    assert diagonal["boom_pitch"] == pytest.approx(29.047, abs=1e-3)


def test_the_trunk_and_leg_links_carry_the_merged_placeholders():
    """PyBullet's links are the rigid groups (each locked motor's link fused with its parent):
    their pitch inertias about their centres of mass, read from the simulator."""
    sim = _backend("pybullet")
    try:
        p, body = sim.client, sim.body_id
        links = sim.link_indices
        pitch, mass = {}, {}
        for name in ("pelvis", "mtorso", "neck", "r_uleg", "r_lleg", "r_talus"):
            info = p.getDynamicsInfo(body, links[name])
            rot = np.array(p.getMatrixFromQuaternion(info[4])).reshape(3, 3)
            pitch[name] = (rot @ np.diag(info[2]) @ rot.T)[1, 1]
            mass[name] = info[0]
    finally:
        sim.close()
    # pelvis + ltorso + both hip yaw and roll links, 6 placeholders (+1 each about y)
    assert mass["pelvis"] == pytest.approx(18.5921, abs=1e-4)
    assert pitch["pelvis"] == pytest.approx(6.115, abs=1e-3)
    # the back pitch servo's body: mtorso + utorso (BackUbx locked), 2 placeholders
    assert mass["mtorso"] == pytest.approx(19.036, abs=1e-3)
    assert pitch["mtorso"] == pytest.approx(3.118, abs=1e-3)
    assert (mass["neck"], pitch["neck"]) == pytest.approx((0.001, 1.0))  # a placeholder alone
    assert pitch["r_uleg"] == pytest.approx(1.09, abs=1e-4)  # 0.09 + 1
    assert pitch["r_lleg"] == pytest.approx(1.076, abs=1e-4)  # 0.076 + 1
    assert pitch["r_talus"] == pytest.approx(2.0133, abs=1e-3)  # talus + foot + sensor + 2


@pytest.mark.parametrize("backend", BACKEND_NAMES)
def test_the_back_pitch_and_the_neck_are_servos_held_at_0(backend):
    """Under TD3's exploration of the held pose the back pitch servo (206.843 N m) and the
    neck's (5 N m, holding its 1 kg m² placeholder) saturate at exactly their torques and give
    way; holding q = 0 they hold their joints still."""
    env = BipedEnv("atlas", backend, "v2")
    try:
        env.reset(seed=0)
        mid, half = ATLAS_V2.joint_range_scale()
        hold = np.clip(-mid / half, -1, 1)
        rng = np.random.default_rng(0)
        torques, angles = [], []
        for _ in range(300):
            *_, terminated, _, _ = env.step(np.clip(hold + rng.normal(0.0, 0.2, 6), -1, 1))
            angle, torque = env.backend.held_servos()
            angles.append(angle)
            torques.append(torque)
            if terminated:
                break
    finally:
        env.close()
    peak = np.max(torques, axis=0)
    np.testing.assert_allclose(peak, [206.843, 5.0], rtol=1e-6)
    assert np.abs(np.array(angles)[:, 1]).max() > 0.01  # the neck gives way


@pytest.mark.parametrize("backend", BACKEND_NAMES)
def test_the_sole_starts_at_the_world_s_height(backend):
    """The world puts the pelvis at 0.9345 m; the sole is 0.935 m below it at q = 0: its
    signed distance to the floor at reset is −0.5 mm (the soft contact's)."""
    sim = _backend(backend)
    try:
        if backend == "mujoco":
            m, d = sim.physics.model.ptr, sim.physics.data.ptr
            mujoco.mj_forward(m, d)
            feet = {sim.physics.model.name2id(f, "body") for f in ATLAS_V2.feet}
            floor = sim.physics.model.name2id("floor", "geom")
            gaps = [
                c.dist
                for c in d.contact[: d.ncon]
                if floor in c.geom and {m.geom_bodyid[g] for g in c.geom} & feet
            ]
        else:
            p, body = sim.client, sim.body_id
            gaps = [
                c[8]
                for link in sim.foot_links
                for c in p.getClosestPoints(body, sim.floor_id, 0.01, linkIndexA=link)
            ]
        assert min(gaps) == pytest.approx(-0.0005, abs=2e-5)
        assert sim.state().torso_pos[2] == pytest.approx(0.9345, abs=1e-6)
    finally:
        sim.close()


@pytest.mark.parametrize("backend", BACKEND_NAMES)
def test_friction_damping_and_contact_are_webots_defaults(backend):
    sim = _backend(backend)
    try:
        if backend == "mujoco":
            m = sim.physics.model
            for name in ATLAS_V2.sagittal_joints:
                assert m.dof_damping[m.jnt_dofadr[m.name2id(name, "joint")]] == 0.1
                assert not m.jnt_limited[m.name2id(name, "joint")]  # no hard stop
            foot_geoms = [
                g for g in range(m.ngeom) if m.geom_bodyid[g] == m.name2id("r_foot", "body")
            ]
            floor = m.name2id("floor", "geom")
            for g in [floor, *foot_geoms]:
                assert m.geom_friction[g, 0] == 1.0
                # ODE's 8 stance springs of 5e4 N/m and dampers of 800 N s/m over the mass
                np.testing.assert_allclose(
                    m.geom_solref[g], [-5e4 * 8 / WORLD_MASS, -800 * 8 / WORLD_MASS], rtol=1e-5
                )
        else:
            p, body = sim.client, sim.body_id
            for j in sim.joint_indices:
                info = p.getJointInfo(body, j)
                assert info[6] == pytest.approx(0.1)  # damping
                assert info[8] > info[9]  # lower > upper: no joint-limit constraint
            assert p.getDynamicsInfo(sim.floor_id, -1)[1] == 1.0
            for link in sim.foot_links:
                info = p.getDynamicsInfo(body, link)
                assert info[1] == 1.0  # friction 1 × the floor's 1
                assert info[5] == 0.5  # restitution 0.5 × the floor's 1
                assert info[9] == pytest.approx(5e4)  # contact stiffness, N/m
                assert info[8] == pytest.approx(800.0)  # contact damping, N s/m
    finally:
        sim.close()


def _drive(backend: str, targets: np.ndarray) -> dict[str, np.ndarray]:
    env = BipedEnv("atlas", backend, "v2")
    try:
        env.reset(seed=0)
        mid, half = ATLAS_V2.joint_range_scale()
        rows = []
        for target in targets:
            *_, terminated, _, _ = env.step(np.clip((target - mid) / half, -1, 1))
            s = env.state
            rows.append((s.joint_pos.copy(), s.joint_vel.copy(), s.joint_torque.copy(),
                         terminated))  # fmt: skip
    finally:
        env.close()
    q, qd, tau, fell = (np.array(c) for c in zip(*rows, strict=True))
    return {"q": q, "qd": qd, "tau": tau, "fell": fell}


@pytest.mark.parametrize("backend", BACKEND_NAMES)
def test_the_servo_law_moves_the_new_body(backend):
    """The right foot lifted (hip 0.8, knee 1.2 rad), then an ankle step of 0.1 rad: a
    first-order lag of 0.1 s, as v1's law. Then a step of −0.7 rad, which commands 7 rad/s:
    the ankle now moves 2.02 kg m² (its two placeholders; v1's foot: 0.02), so the motor
    saturates at its 220 N m and the foot accelerates at ≈ 220 / 2.02 rad/s² instead."""
    lift = 250
    targets = np.zeros((lift + 100 + 10, 6))
    targets[:, 0], targets[:, 1] = 0.8, 1.2
    targets[lift : lift + 100, 2] = 0.1
    targets[lift + 100 :, 2] = -0.6
    run = _drive(backend, targets)
    assert not run["fell"].any()
    ankle = run["q"][lift - 1 : lift + 100, 2] - run["q"][lift - 1, 2]
    t = 0.004 * np.arange(len(ankle))
    np.testing.assert_allclose(ankle, 0.1 * (1 - np.exp(-10 * t)), atol=0.005)
    torque = run["tau"][lift + 100 : lift + 105, 2]
    np.testing.assert_allclose(torque, -220.0, rtol=1e-6)  # at the limit, 5 steps on
    accel = np.diff(run["qd"][lift + 99 : lift + 105, 2]) / 0.004
    np.testing.assert_allclose(accel, -220.0 / 2.019, rtol=0.1)


@pytest.mark.parametrize("backend", BACKEND_NAMES)
def test_q_zero_held_stands_1000_steps(backend):
    """The authors' reset pose, held: 1000 steps up, 600 = alive 1000 − 0.2 × two straight
    knees at the limit of the authors' normalisation for every step, electricity ≈ 0."""
    env = BipedEnv("atlas", backend, "v2")
    try:
        env.reset(seed=0)
        mid, half = ATLAS_V2.joint_range_scale()
        hold = np.clip(-mid / half, -1, 1)
        total = 0.0
        for _ in range(1000):
            _, reward, terminated, _, info = env.step(hold)
            total += reward
            assert not terminated
        assert total == pytest.approx(600.0, abs=1.0)
        assert abs(info["x_position"]) < 0.005
        assert env.state.torso_pos[2] == pytest.approx(0.9345, abs=0.002)
    finally:
        env.close()


@pytest.mark.parametrize("backend", BACKEND_NAMES)
def test_the_observation_is_the_authors(backend):
    """gym_webots' entries in the suite's 22: height change, two zeros, 0.3 × (forward,
    vertical, lateral) speed, roll / π, pitch / π, per joint their normalised position and
    half its change over a step, the two contacts."""
    env = BipedEnv("atlas", backend, "v2")
    try:
        obs, _ = env.reset(seed=0)
        np.testing.assert_allclose(obs[8:20:2], [-35 / 80, 1.0, 0.0] * 2, atol=1e-6)
        rng = np.random.default_rng(1)
        for _ in range(30):
            obs, *_ = env.step(rng.uniform(-1, 1, 6))
        s = env.state
        offset, scale = np.array(OBS_NORM).T
        np.testing.assert_allclose(obs[8:20:2], (s.joint_pos - offset) / scale, atol=1e-6)
        np.testing.assert_allclose(obs[9:20:2], 0.5 * 0.004 * s.joint_vel / scale, atol=1e-6)
        assert obs[1] == obs[2] == 0.0
        assert obs[3] == pytest.approx(0.3 * s.torso_lin_vel[0], abs=1e-6)
        assert obs[4] == pytest.approx(0.3 * s.torso_lin_vel[2], abs=1e-6)
        assert obs[7] == pytest.approx(s.torso_rpy[1] / math.pi, abs=1e-6)
        assert obs[0] == pytest.approx(s.torso_pos[2] - 0.9345, abs=1e-6)
    finally:
        env.close()


def test_v0_and_v1_are_unchanged():
    from bipedbench.robots.atlas import ATLAS, ATLAS_V1

    assert ATLAS.contact is None and ATLAS_V1.contact is None
    assert all(b.joint is None or b.joint.limited for b in ATLAS_V1.bodies)
    assert ATLAS_V2.total_mass() == pytest.approx(WORLD_MASS, abs=1e-4)
