"""Walker2d v1 (Roboschool's walker): model, progress potential, joint ranges, kwargs,
v0 unchanged, and live parity with pybullet_envs' Walker2DBulletEnv-v0 where it is
installed (``.ci/run`` installs it)."""

from __future__ import annotations

import importlib.util
import json
import math
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import bipedbench
from bipedbench.backends import make_backend
from bipedbench.robots.registry import ROBOTS
from bipedbench.robots.walker2d import HINGE, ROBOSCHOOL_PARTS
from tests.conftest import BACKEND_NAMES

ROOT = Path(__file__).resolve().parents[2]

V1 = {b: f"bipedbench/Walker2d-{b}-v1" for b in BACKEND_NAMES}
V2 = {b: f"bipedbench/Walker2d-{b}-v2" for b in BACKEND_NAMES}
GOLDEN = Path(__file__).resolve().parents[1] / "data" / "v0_golden.npz"
#: v1 trajectories recorded before v2 existed (the same seeds and actions as GOLDEN; keys
#: ``Walker2d-<backend>-v1[-roboschool]/obs|rew``).
GOLDEN_V1 = Path(__file__).resolve().parents[1] / "data" / "v1_golden.npz"


def v1_model(joint_ranges: str = "paper"):
    return ROBOTS.get("walker2d").model("v1", joint_ranges=joint_ranges)


@pytest.mark.parametrize("backend", BACKEND_NAMES)
def test_v1_inertias_are_what_pybullets_mjcf_importer_gives(backend):
    """Pitch inertias read back from each simulator: Roboschool's torso / thigh / shank /
    foot 0.1126 / 0.1452 / 0.1069 / 0.0528 kg m² (measured in pybullet_envs)."""
    m = v1_model()
    sim = make_backend(backend, m.description, m.sim_settings)
    bodies = sim.model_figures().bodies
    sim.close()
    expected = {"torso": 0.11264, "thigh": 0.14517, "shank": 0.10690, "foot": 0.05278}
    for part, pitch in expected.items():
        name = part if part == "torso" else f"right_{part}"
        # The largest principal moment is the pitch (transverse) one for every segment.
        assert bodies[name].principal_inertia[-1] == pytest.approx(pitch, abs=2e-5), name
    assert bodies["torso"].mass == pytest.approx(3.66519, abs=1e-5)


@pytest.mark.parametrize("backend", BACKEND_NAMES)
def test_v1_pitch_hinge_is_on_the_floor(make_env, backend):
    """Turning the planar pitch joint alone swings the torso about a point 1.25 m below
    its centre (walker2d.xml's hinge at the world origin), on both simulators."""
    env = make_env(V1[backend])
    env.reset(seed=0)
    sim = env.unwrapped.backend
    angle = 0.3
    if backend == "mujoco":
        import mujoco

        sim.physics.named.data.qpos["root_pitch"] = angle
        mujoco.mj_forward(sim.physics.model.ptr, sim.physics.data.ptr)
    else:
        sim.client.resetJointState(sim.body_id, sim.planar_joint_indices[2], angle, 0.0)
    state = sim.state()
    r = -HINGE[2]
    np.testing.assert_allclose(
        state.torso_pos, [r * math.sin(angle), 0, r * math.cos(angle)], atol=1e-9
    )
    assert state.torso_rpy[1] == pytest.approx(angle)
    hinge = state.site_pos[ROBOSCHOOL_PARTS.index("root_pitch_link")]
    np.testing.assert_allclose(hinge, 0.0, atol=1e-6)


def test_v1_sites_agree_between_backends():
    """The 17 progress points are the same on both simulators at reset, and in flight."""
    envs = [gym.make(V1[b]).unwrapped for b in BACKEND_NAMES]
    states = []
    for env in envs:
        env.reset(seed=3)
        states.append([env.state.site_pos.copy()])
        for _ in range(3):  # the feet start 4 cm up: still in the air
            env.step(np.full(6, 0.2))
            states[-1].append(env.state.site_pos.copy())
        env.close()
    mj, pb = (np.array(s) for s in states)
    assert mj.shape == (4, len(ROBOSCHOOL_PARTS), 3)
    np.testing.assert_allclose(mj[0], pb[0], atol=1e-6)  # PyBullet: float32 in places
    # PyBullet reads the link poses one internal substep stale (Roboschool's reads): the
    # hinge points, 1.25 m from the torso's centre of mass, move fastest and lag most.
    legs = [i for i, n in enumerate(ROBOSCHOOL_PARTS) if n.startswith(("right", "left"))]
    np.testing.assert_allclose(mj[1:, legs], pb[1:, legs], atol=0.01)
    np.testing.assert_allclose(mj[1:], pb[1:], atol=0.05)
    assert np.abs(mj[3] - mj[0]).max() > 0.01, "the robot moved"


@pytest.mark.parametrize("backend", BACKEND_NAMES)
def test_v1_progress_is_the_change_of_the_mean_of_roboschools_parts(make_env, backend):
    env = make_env(V1[backend])
    env.reset(seed=1)
    base = env.unwrapped
    dt = base.dt
    rng = np.random.default_rng(0)
    mean_x = float(base.state.site_pos[:, 0].mean())
    torso_moves, progress = [], []
    for _ in range(15):
        torso_x = base.state.torso_pos[0]
        _, _, term, _, info = env.step(rng.uniform(-1, 1, 6))
        new_mean = float(base.state.site_pos[:, 0].mean())
        # potential = −(1000 − x̄)/dt (the target is far ahead on the x axis, y ≡ 0)
        assert info["reward_progress"] == pytest.approx((new_mean - mean_x) / dt, abs=1e-6)
        torso_moves.append((base.state.torso_pos[0] - torso_x) / dt)
        progress.append(info["reward_progress"])
        mean_x = new_mean
        if term:
            break
    assert not np.allclose(progress, torso_moves, atol=1e-3), "not the torso's speed"


@pytest.mark.parametrize("backend", BACKEND_NAMES)
def test_roboschool_joint_ranges_flip_the_knee(backend):
    """joint_ranges="roboschool": the stock ranges, and the stock knee sign (walker2d.xml
    turns the knee about −y) in the action and the observation."""
    paper = gym.make(V1[backend]).unwrapped
    stock = gym.make(V1[backend], joint_ranges="roboschool").unwrapped
    ranges = np.degrees(stock.robot.joint_ranges())
    np.testing.assert_allclose(ranges[:3], [(-150, 0), (0, 150), (-45, 45)])
    np.testing.assert_allclose(np.degrees(paper.robot.joint_ranges())[0], (-25, 115))
    start = np.array([-0.05, 0.5, 0.0, -0.05, 0.5, 0.0])
    action = np.array([0.0, 1.0, 0.0, 0.0, 0.0, 0.0])  # right knee only
    knee = {}
    for name, env in (("paper", paper), ("stock", stock)):
        obs, _ = env.reset(seed=0, options={"joint_angles": start})
        # the knee's normalised angle over the same 0…150° range, with the model's sign
        expected = 2 * (0.5 - math.radians(75)) / math.radians(150)
        assert obs[10] == pytest.approx(expected if name == "paper" else -expected, abs=1e-6)
        env.step(action)
        knee[name] = env.state.joint_pos[1] - 0.5
        env.close()
    assert knee["paper"] > 0.01, "paper: +1 flexes the knee"
    assert knee["stock"] < -0.01, "roboschool: +1 extends it, as in walker2d.xml"


def test_env_kwargs_and_reset_options_are_checked():
    with pytest.raises(ValueError, match=r"joint_ranges must be one of paper, roboschool"):
        gym.make(V1["mujoco"], joint_ranges="human")
    with pytest.raises(ValueError, match=r"Walker2d-v0 takes no env kwarg\(s\) \['joint_ranges'\]"):
        gym.make("bipedbench/Walker2d-mujoco-v0", joint_ranges="paper")
    with pytest.raises(ValueError, match="has no version 'v9'"):
        bipedbench.env_id("walker2d", "mujoco", "v9")
    env = gym.make(V1["mujoco"])
    with pytest.raises(ValueError, match="unknown reset option"):
        env.reset(options={"start": 1})
    with pytest.raises(ValueError, match="joint_angles must be 6 finite"):
        env.reset(options={"joint_angles": [0.0] * 5})
    _, info = env.reset(options={"joint_angles": [0.1, 0.2, 0.0, -0.1, 0.3, 0.05]})
    np.testing.assert_allclose(info["joint_angles"], [0.1, 0.2, 0.0, -0.1, 0.3, 0.05], atol=1e-12)
    env.close()


def test_latest_walker2d_is_v2_and_atlas_is_v2():
    assert bipedbench.env_id("walker2d", "pybullet") == V2["pybullet"]
    assert bipedbench.env_id("atlas", "pybullet") == "bipedbench/Atlas-pybullet-v2"
    assert "bipedbench/Atlas-pybullet-v1" in bipedbench.registered_env_ids()
    assert "bipedbench/Atlas-pybullet-v0" in bipedbench.registered_env_ids()
    assert "bipedbench/Walker2d-pybullet-v0" in bipedbench.registered_env_ids()


def replay(env: gym.Env, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Observations and rewards of ``actions`` from reset seed 5, as the goldens were made
    (each episode end resets with the number of steps so far as the seed)."""
    obs, _ = env.reset(seed=5)
    observations, rewards = [obs], []
    for a in actions:
        obs, r, term, trunc, _ = env.step(a)
        observations.append(obs)
        rewards.append(r)
        if term or trunc:
            observations.append(env.reset(seed=len(rewards))[0])
    env.close()
    return np.array(observations), np.array(rewards)


@pytest.mark.parametrize("env_id", sorted(k for k in np.load(GOLDEN) if k.endswith("/obs")))
def test_v0_ids_behave_exactly_as_before_v1(env_id):
    """The v0 trajectories recorded before v1 existed (same seeds, same random actions)."""
    data = np.load(GOLDEN)
    name = env_id.removesuffix("/obs")
    env = gym.make(f"bipedbench/{name}")
    observations, rewards = replay(env, data["actions"])
    np.testing.assert_allclose(observations, data[f"{name}/obs"], rtol=0, atol=1e-5)
    np.testing.assert_allclose(rewards, data[f"{name}/rew"], rtol=0, atol=1e-5)


@pytest.mark.parametrize("key", sorted(k for k in np.load(GOLDEN_V1) if k.endswith("/obs")))
def test_v1_ids_behave_exactly_as_before_v2(key):
    """v2 changed how PyBullet builds the walker; v1 stays as it was: bit for bit on the
    machine that recorded it, to rounding on another CPU or simulator release (an AMD EPYC
    with MuJoCo 4.2 put one reward of 150 one ulp off the Intel/MuJoCo 4.0 recording)."""
    data = np.load(GOLDEN_V1)
    name = key.removesuffix("/obs")
    ranges = "roboschool" if name.endswith("-roboschool") else "paper"
    env = gym.make(f"bipedbench/{name.removesuffix('-roboschool')}", joint_ranges=ranges)
    observations, rewards = replay(env, data["actions"])
    np.testing.assert_allclose(observations, data[f"{name}/obs"], rtol=0, atol=1e-9)
    np.testing.assert_allclose(rewards, data[f"{name}/rew"], rtol=0, atol=1e-9)


def test_run_records_the_env_version_and_kwargs(tmp_path):
    from typer.testing import CliRunner

    from bipedbench.cli import app
    from bipedbench.training.runs import read_run_config

    out = tmp_path / "run"
    args = ["run", "--backend", "mujoco", "--agent", "td3", "--hidden-sizes", "8,8"]
    args += ["--env-kwargs", "joint_ranges=roboschool", "--steps", "300", "--start-steps", "200"]
    args += ["--eval-every", "300", "--eval-episodes", "1", "--no-progress", "--threads", "1"]
    result = CliRunner().invoke(app, [*args, "--out", str(out)])
    assert result.exit_code == 0, result.output
    config = json.loads((out / "config.json").read_text())
    assert config["gym_id"] == V2["mujoco"]
    assert config["run"]["env"]["version"] == "v2"
    assert config["run"]["env"]["env_kwargs"] == {"joint_ranges": "roboschool"}
    result = CliRunner().invoke(app, ["eval", str(out), "--backend", "pybullet", "--episodes", "1"])
    assert result.exit_code == 0 and V2["pybullet"] in result.output, result.output
    # A config.json written before env versions existed names no version: that was v0.
    del config["run"]["env"]["version"], config["run"]["env"]["env_kwargs"]
    (out / "config.json").write_text(json.dumps(config))
    with pytest.raises(ValueError, match=r"run.env names .*-v0, but the run trained on .*-v2"):
        read_run_config(out)  # (this one did train on v2: an edited config is refused)
    config["gym_id"] = "bipedbench/Walker2d-mujoco-v0"
    (out / "config.json").write_text(json.dumps(config))
    assert read_run_config(out).env.version == "v0"
    bad = CliRunner().invoke(
        app, [*args, "--env-kwargs", "joint_ranges", "--out", str(tmp_path / "b")]
    )
    assert bad.exit_code != 0 and "KEY=VALUE" in bad.output


# --- live parity with pybullet_envs ----------------------------------------------------


@pytest.mark.skipif(
    importlib.util.find_spec("gym") is None,
    reason="gym 0.23.1 is not installed (benchmarks/lib/roboschool_parity.py: install lines)",
)
def test_paired_episodes_match_roboschools_walker():
    """Same start angles, same actions: bipedbench v2 (joint_ranges="roboschool") and
    pybullet_envs' Walker2DBulletEnv-v0 simulate the same thing to the last bit (joint
    angles and speeds at every step), and every reward term agrees to rounding: the parity
    benchmark's ``--check`` (its harness lives beside it, in benchmarks/lib/)."""
    done = subprocess.run(
        [sys.executable, "-m", "benchmarks.experiments.roboschool_parity", "--check"],
        cwd=ROOT, capture_output=True, text=True,
    )  # fmt: skip
    if done.returncode == 2:
        pytest.skip(f"pybullet_envs unavailable: {done.stderr.strip()}")
    assert done.returncode == 0, done.stdout + done.stderr
    assert "paired episodes, 0 failure(s)" in done.stdout
