"""Both backends build the same model from one robot description.

What must match between MuJoCo and PyBullet: total and per-body mass, world centres of
mass and principal inertias, joint anchors (hence link lengths), joint ranges, and the
sign convention of every sagittal joint. What may differ (and is documented in the env
docstring): contact model, solver, joint-limit softness, armature.
"""

from __future__ import annotations

import numpy as np
import pytest

from bipedbench.backends import make_backend
from bipedbench.backends.pybullet_backend import SETTINGS as PYBULLET_SETTINGS
from bipedbench.robots.description import capsule_inertial
from bipedbench.robots.registry import ROBOTS
from tests.conftest import BACKEND_NAMES

#: Every model an env id can build: (robot, version, env kwargs), named for the test ids.
MODELS = {
    f"{robot}-{version}" + "".join(f"-{v}" for v in kwargs.values()): (robot, version, kwargs)
    for robot in ROBOTS.names()
    for version in ROBOTS.get(robot).versions
    for kwargs in (
        [{"joint_ranges": "paper"}, {"joint_ranges": "roboschool"}]
        if "joint_ranges" in ROBOTS.get(robot).kwargs(version)
        else [{}]
    )
}


def model(name: str):
    robot, version, kwargs = MODELS[name]
    return ROBOTS.get(robot).model(version, **kwargs)


@pytest.fixture(scope="module")
def figures():
    out = {}
    for name in MODELS:
        m = model(name)
        for backend in BACKEND_NAMES:
            sim = make_backend(backend, m.description, m.sim_settings)
            out[name, backend] = sim.model_figures()
            sim.close()
    return out


@pytest.mark.parametrize("name", MODELS)
def test_backends_agree_on_model_figures(figures, name):
    mj, pb = figures[name, "mujoco"], figures[name, "pybullet"]
    desc = model(name).description
    # With the importer layout (Walker2d v1) PyBullet's MJCF importer reads the numbers in
    # float32, as for pybullet_envs' walker: relative differences up to ~1e-7.
    float32 = PYBULLET_SETTINGS[model(name).sim_settings].importer_layout
    rel, angle = (1e-6, 1e-6) if float32 else (1e-9, 1e-9)
    assert mj.total_mass == pytest.approx(desc.total_mass(), rel=1e-9)
    assert pb.total_mass == pytest.approx(desc.total_mass(), rel=rel)
    assert mj.bodies.keys() == pb.bodies.keys() == {b.name for b in desc.bodies}
    for name in mj.bodies:
        a, b = mj.bodies[name], pb.bodies[name]
        assert a.mass == pytest.approx(b.mass, rel=rel), name
        np.testing.assert_allclose(a.com, b.com, atol=1e-6, err_msg=name)
        np.testing.assert_allclose(
            a.principal_inertia, b.principal_inertia, rtol=1e-5, atol=1e-9, err_msg=name
        )
    assert mj.joint_ranges.keys() == pb.joint_ranges.keys()
    for name, (lo, hi) in mj.joint_ranges.items():
        assert pb.joint_ranges[name] == pytest.approx((lo, hi), abs=angle), name
        if desc.joint(name).limited:
            assert desc.joint(name).range == pytest.approx((lo, hi), abs=1e-9), name
        else:  # no hard stop on either simulator (Atlas-v2)
            assert (lo, hi) == (-np.inf, np.inf), name
        np.testing.assert_allclose(
            mj.joint_anchors[name], pb.joint_anchors[name], atol=1e-6, err_msg=name
        )


def test_walker2d_figures_are_roboschool_s(figures):
    """Link lengths, ranges and masses of Roboschool's walker (density 1000 capsules)."""
    fig = figures["walker2d-v0", "mujoco"]
    anchors = fig.joint_anchors
    for side in ("right", "left"):
        assert anchors[f"{side}_hip"][2] == pytest.approx(1.05)
        assert anchors[f"{side}_knee"][2] == pytest.approx(0.60)
        assert anchors[f"{side}_ankle"][2] == pytest.approx(0.10)
        assert np.degrees(fig.joint_ranges[f"{side}_hip"]) == pytest.approx((-25, 115))
        assert np.degrees(fig.joint_ranges[f"{side}_knee"]) == pytest.approx((0, 150))
        assert np.degrees(fig.joint_ranges[f"{side}_ankle"]) == pytest.approx((-45, 45))
    # Torso capsule r = 0.05, 0.4 long: ρ(πr²L + 4/3 πr³).
    assert fig.bodies["torso"].mass == pytest.approx(
        1000 * np.pi * (0.05**2 * 0.4 + 4 / 3 * 0.05**3)
    )
    assert fig.total_mass == pytest.approx(23.677, abs=1e-3)


def test_capsule_inertia_matches_mujoco_s_own_computation():
    """Our explicit capsule inertia equals what MuJoCo derives from the geometry."""
    import mujoco

    xml = """<mujoco><worldbody><body><freejoint/>
      <geom type="capsule" fromto="0 0 0 0.2 0 0.1" size="0.06" density="1000"/>
    </body></worldbody></mujoco>"""
    model = mujoco.MjModel.from_xml_string(xml)
    ours = capsule_inertial(0.06, (0, 0, 0), (0.2, 0, 0.1))
    assert ours.mass == pytest.approx(model.body_mass[1], rel=1e-9)
    np.testing.assert_allclose(
        np.sort(np.linalg.eigvalsh(ours.tensor())), np.sort(model.body_inertia[1]), rtol=1e-6
    )
    np.testing.assert_allclose(ours.com, model.body_ipos[1], atol=1e-12)


@pytest.mark.parametrize("backend", BACKEND_NAMES)
@pytest.mark.parametrize("name", MODELS)
def test_positive_angles_are_flexion(backend, name):
    """Positive hip/knee angles swing the distal segment forward/backward as in humans,
    positive ankle angles lift the toes: checked on link poses from the simulator."""
    m = model(name)
    desc = m.description
    sim = make_backend(backend, desc, m.sim_settings)
    # Right hip +0.5 rad (flexion), right knee +0.5 (flexion), right ankle +0.3 (dorsi).
    sim.reset(np.array([0.5, 0.0, 0.0, 0.0, 0.0, 0.0]))
    poses = sim.link_poses()
    thigh, shank = (
        desc.joint_body(desc.sagittal_joints[0]),
        desc.joint_body(desc.sagittal_joints[1]),
    )
    hip_x = poses[thigh.name][0][0]
    assert poses[shank.name][0][0] > hip_x + 0.05, "hip flexion moves the knee forward"
    sim.reset(np.array([0.0, 0.5, 0.0, 0.0, 0.0, 0.0]))
    poses = sim.link_poses()
    foot = desc.joint_body(desc.sagittal_joints[2])
    assert poses[foot.name][0][0] < poses[shank.name][0][0] - 0.05, (
        "knee flexion moves the ankle back"
    )
    sim.reset(np.zeros(6))
    toe_level = _foot_tip_z(poses := sim.link_poses(), foot.name)
    sim.reset(np.array([0.0, 0.0, 0.3, 0.0, 0.0, 0.0]))
    assert _foot_tip_z(sim.link_poses(), foot.name) > toe_level + 0.01, (
        "dorsiflexion lifts the toes"
    )
    del poses
    sim.close()


def _foot_tip_z(poses, foot: str) -> float:
    """Height of a point 10 cm ahead of the ankle along the foot's own x axis."""
    from bipedbench.geometry import quat_to_matrix

    pos, quat = poses[foot]
    return float((pos + quat_to_matrix(quat) @ np.array([0.1, 0.0, 0.0]))[2])
