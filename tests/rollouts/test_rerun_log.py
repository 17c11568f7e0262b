"""Rollouts logged to rerun: the .rrd reads back with rerun itself, with the documented tree."""

from __future__ import annotations

import importlib
import importlib.util
from pathlib import Path

import numpy as np
import pyarrow as pa
import pytest
from rerun.chunk import RrdReader
from typer.testing import CliRunner

from bipedbench.cli import app
from bipedbench.rewards.default import DEFAULT_TERMS
from bipedbench.robots.registry import ROBOTS
from bipedbench.rollouts.rerun_log import log_rollout, write_rrd
from bipedbench.rollouts.rollout import make_env, make_policy, run_rollout
from bipedbench.training.evaluation import load_run_policy
from tests.conftest import BACKEND_NAMES

MAX_STEPS = 8
SEED = 3
HAVE_GAIT = importlib.util.find_spec("bipedbench.rewards.gait") is not None
CASES = [(r, b) for r in ROBOTS.names() for b in BACKEND_NAMES]


def read_rrd(path: Path) -> list[dict[str, dict[str, list]]]:
    """Per recording: entity path → {column: values}, rows sorted by ``step``; static data
    under ``"static"``."""
    reader = RrdReader(path)
    recordings = []
    for store in reader.recordings():
        entities: dict[str, dict[str, list]] = {}
        for chunk in reader.stream(store=store):
            batch = chunk.to_record_batch()
            cols = {
                # Durations (sim_time) as integer nanoseconds: pyarrow's timedelta is µs.
                f.name: (col.cast(pa.int64()) if pa.types.is_duration(f.type) else col).to_pylist()
                for f, col in zip(batch.schema, batch.columns, strict=True)
                if f.name != "rerun.controls.RowId"
            }
            ent = entities.setdefault(chunk.entity_path.lstrip("/"), {})
            if chunk.is_static:
                ent.setdefault("static", []).append(cols)
                continue
            for name, values in cols.items():
                ent.setdefault(name, []).extend(values)
        for ent in entities.values():
            if "step" in ent:
                order = np.argsort(ent["step"], kind="stable")
                for name in ent.keys() - {"static"}:
                    ent[name] = [ent[name][i] for i in order]
        recordings.append(entities)
    return recordings


@pytest.fixture(scope="module", params=CASES, ids=[f"{r}-{b}" for r, b in CASES])
def logged(request, tmp_path_factory):
    """(robot, backend, episode, recording) of a short random rollout."""
    robot, backend = request.param
    env = make_env(robot, backend)
    try:
        (episode,) = run_rollout(
            env, make_policy("random", SEED), seed=SEED, max_steps=MAX_STEPS, policy_name="random"
        )
        path = write_rrd([episode], env.unwrapped.robot, tmp_path_factory.mktemp("rrd") / "r.rrd")
    finally:
        env.close()
    (recording,) = read_rrd(path)
    return robot, backend, episode, recording


def test_entity_tree_has_every_link_joint_and_reward_term(logged):
    robot, _, _, rec = logged
    desc = ROBOTS.get(robot).model().description
    expected = {"world", "world/floor", "events", "return", "reward/total"}
    for body in desc.bodies:
        expected.add(f"world/robot/{body.name}")
        if body.geoms:
            expected.add(f"world/robot/{body.name}/collision")
    for joint in desc.sagittal_joints:
        expected |= {f"joints/{joint}/{q}" for q in ("angle", "velocity", "torque")}
        expected.add(f"actions/{joint}")
    expected |= {f"contacts/{foot}" for foot in desc.feet}
    expected |= {f"reward/default/{term}" for term in DEFAULT_TERMS}
    expected |= {f"obs/{i}" for i in range(22)}
    assert expected <= set(rec), sorted(expected - set(rec))
    gait_paths = {p for p in rec if p.startswith("reward/gait/")}
    texts = rec["events"]["TextLog:text"]
    if HAVE_GAIT:
        assert gait_paths
    else:
        assert not gait_paths
        assert any("bipedbench.rewards.gait is not available" in t[0] for t in texts)


def test_one_row_per_step_on_both_timelines(logged):
    _, _, episode, rec = logged
    n = episode.n_steps
    # Short either way: cut at MAX_STEPS (truncated) or fallen before (terminated).
    assert 0 < n <= MAX_STEPS and episode.terminated != episode.truncated
    body = f"world/robot/{episode.bodies[0]}"
    assert rec[body]["step"] == list(range(n + 1))
    assert rec[f"joints/{episode.joints[0]}/angle"]["step"] == list(range(n + 1))
    assert rec[f"actions/{episode.joints[0]}"]["step"] == list(range(1, n + 1))
    assert rec["reward/default/alive"]["step"] == list(range(1, n + 1))
    assert len(rec["obs/21"]["step"]) == n + 1
    # sim_time is a duration timeline (ns); one control step apart.
    t = np.array(rec[body]["sim_time"]) / 1e9
    dt = ROBOTS.get(logged[0]).model().description.control_dt
    np.testing.assert_allclose(np.diff(t), dt, atol=1e-8)
    ret = np.array(rec["return"]["Scalars:scalars"])[:, 0]
    np.testing.assert_allclose(ret, np.cumsum(episode.reward))
    np.testing.assert_allclose(ret[-1], episode.total_return)


def test_logged_link_poses_equal_the_simulator_at_those_steps(logged):
    robot, backend, episode, rec = logged
    n = episode.n_steps
    check = {0, n // 2, n}
    env = make_env(robot, backend)
    try:
        policy = make_policy("random", SEED)
        obs, _ = env.reset(seed=SEED)
        for step in range(n + 1):
            if step in check:
                for body, (pos, quat) in env.unwrapped.backend.link_poses().items():
                    ent = rec[f"world/robot/{body}"]
                    np.testing.assert_allclose(
                        ent["Transform3D:translation"][step][0], pos, atol=1e-6
                    )
                    x, y, z, w = ent["Transform3D:quaternion"][step][0]
                    np.testing.assert_allclose([w, x, y, z], quat, atol=1e-6)
            if step < n:
                obs, *_ = env.step(policy(obs))
    finally:
        env.close()
    angles = np.array(rec[f"joints/{episode.joints[1]}/angle"]["Scalars:scalars"])[:, 0]
    np.testing.assert_array_equal(angles, episode.joint_pos[:, 1])


def test_several_episodes_are_separate_recordings_in_one_file(tmp_path):
    env = make_env("walker2d", "mujoco")
    try:
        path = log_rollout(env, make_policy("zero"), tmp_path / "two.rrd", episodes=2, max_steps=4)
    finally:
        env.close()
    assert path == tmp_path / "two.rrd"
    recordings = read_rrd(path)
    assert len(recordings) == 2
    for rec in recordings:
        assert rec["world/robot/torso"]["step"] == list(range(5))


def test_load_policy_errors_clearly(tmp_path):
    env = make_env("walker2d", "mujoco")
    try:
        with pytest.raises(FileNotFoundError, match="no run directory"):
            load_run_policy(tmp_path / "missing", env)
        with pytest.raises(ValueError, match="not a bipedbench run directory"):
            load_run_policy(tmp_path, env)
    finally:
        env.close()


# --- CLI ------------------------------------------------------------------------------------


def invoke(*args: str):
    return CliRunner().invoke(app, ["rollout", *args])


def test_cli_writes_rrd_and_png(tmp_path):
    rrd, png = tmp_path / "walk.rrd", tmp_path / "walk.png"
    result = invoke(
        "--policy", "hold", "--backend", "pybullet", "--max-steps", "6",
        "--rrd", str(rrd), "--png", str(png), "--seed", "1",
    )  # fmt: skip
    assert result.exit_code == 0, result.output
    assert "episode 0 (seed 1): 6 steps" in result.output
    (rec,) = read_rrd(rrd)
    assert rec["world/robot/torso"]["step"] == list(range(7))
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--backend", "gazebo"], "Invalid value for '--backend'"),
        (["--robot", "cassie"], "'cassie' is not one of 'atlas', 'walker2d'"),
        (["--policy", "smart"], "unknown policy 'smart'"),
        (["--rrd", "/nonexistent-dir/x.rrd"], "does not exist"),
        (["--episodes", "0"], "episodes"),
        (["missing-run-dir"], "no run directory"),
        (["some-run", "--policy", "zero"], "not both"),
    ],
)
def test_cli_rejects_bad_input(args, message, tmp_path):
    args = [*args] if "--rrd" in args else [*args, "--rrd", str(tmp_path / "x.rrd")]
    result = invoke(*args, "--max-steps", "2")
    assert result.exit_code != 0
    assert message in result.output
    assert not (tmp_path / "x.rrd").exists()


def test_cli_unwritable_output(tmp_path):
    # A path under a regular file cannot be written by anyone, root included (a directory
    # without write permission would not stop root, and the test would prove nothing).
    blocker = tmp_path / "a_file"
    blocker.write_text("x")
    result = invoke("--policy", "zero", "--rrd", str(blocker / "x.rrd"), "--max-steps", "2")
    assert result.exit_code != 0
    assert "cannot write" in result.output


def test_cli_spawn_without_display_says_so(tmp_path, monkeypatch):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    rrd = tmp_path / "x.rrd"
    result = invoke("--policy", "zero", "--max-steps", "2", "--rrd", str(rrd), "--spawn")
    assert result.exit_code == 1
    assert "no display" in result.output
    assert rrd.exists()


def test_gait_terms_and_events_are_logged_when_the_gait_module_exists(tmp_path, monkeypatch):
    """With a stand-in gait module (real physics, scripted gait result) the gait data lands."""
    import sys
    import types

    class Result:
        def __init__(self, contacts, joint_angles):
            n = len(contacts)
            self.terms = {"rs": np.zeros(n), "rn": np.full(n, 0.05)}
            self.right_strikes, self.left_strikes = np.array([0, 3]), np.array([1])
            self.terminated_at = n - 1

    fake = types.ModuleType("bipedbench.rewards.gait")
    fake.gait_rewards = Result
    monkeypatch.setitem(sys.modules, "bipedbench.rewards.gait", fake)
    env = make_env("walker2d", "mujoco")
    try:
        path = log_rollout(env, make_policy("zero"), tmp_path / "g.rrd", max_steps=5)
    finally:
        env.close()
    (rec,) = read_rrd(path)
    assert rec["reward/gait/rn"]["step"] == [1, 2, 3, 4, 5]
    # Transition t of the gait reward is step t + 1.
    assert rec["gait/heel_strike/right_foot"]["step"] == [1, 4]
    assert rec["gait/heel_strike/left_foot"]["step"] == [2]
    assert rec["gait/boundary"]["step"] == [1, 4]
    events = [(s, t[0]) for s, t in zip(rec["events"]["step"], rec["events"]["TextLog:text"],
                                          strict=True)]  # fmt: skip
    assert (4, "gait boundary: gait 0 = steps 1..3 (3 steps)") in events
    assert any(s == 5 and "double support" in t for s, t in events)
