"""A user's path end to end: train briefly (logging the best policy to rerun), then
re-evaluate and log the policy on the other backend."""

from __future__ import annotations

import json

from typer.testing import CliRunner

from bipedbench.cli import app
from tests.conftest import SMALL
from tests.rollouts.test_rerun_log import read_rrd


def test_train_eval_and_rollout_on_the_other_backend(tmp_path):
    runner = CliRunner()
    run_dir = tmp_path / "run"
    result = runner.invoke(
        app,
        [
            "run", "--backend", "mujoco", "--robot", "walker2d", "--agent", "atd3_rnn",
            "--steps", "400", "--start-steps", "200", "--eval-every", "200",
            "--eval-episodes", "1", "--no-progress", "--out", str(run_dir),
            "--actor-gru", "16", "--actor-hidden", "16", "--critic-gru", "16",
            "--critic-action", "8", "--critic-hidden", "16", "--log-rerun",
        ],
    )  # fmt: skip
    assert result.exit_code == 0, result.output
    best = json.loads((run_dir / "best_policy.json").read_text())
    logged = sorted(p.name for p in (run_dir / "rerun").glob("*.rrd"))
    assert f"best_step{best['step']}.rrd" in logged
    (episode,) = read_rrd(run_dir / "rerun" / f"best_step{best['step']}.rrd")
    assert episode["world/robot/torso"]["step"][0] == 0
    result = runner.invoke(app, ["eval", str(run_dir), "--backend", "pybullet", "--json"])
    assert result.exit_code == 0, result.output
    summary = json.loads(result.output.strip().splitlines()[-1])
    assert summary["env"] == "bipedbench/Walker2d-pybullet-v2" and summary["episodes"] == 10
    rrd = tmp_path / "walk.rrd"
    result = runner.invoke(
        app,
        ["rollout", str(run_dir), "--backend", "pybullet", "--rrd", str(rrd), "--max-steps", "30"],
    )
    assert result.exit_code == 0, result.output
    (recording,) = read_rrd(rrd)
    steps = recording["world/robot/torso"]["step"]
    assert steps[0] == 0 and len(steps) >= 2


def test_rollout_of_an_env_id_run_rolls_out_on_that_env(tmp_path):
    """A run trained with ``--env ID`` is rolled out on that env by default (not on the
    fallback Walker2d), and a ``--env`` run on a non-robot env is refused, saying why."""
    runner = CliRunner()
    run_dir = tmp_path / "atlas"
    result = runner.invoke(app, ["run", "--env", "bipedbench/Atlas-mujoco-v1", *SMALL,
                                 "--steps", "200", "--start-steps", "100", "--eval-every", "200",
                                 "--no-progress", "--out", str(run_dir)])  # fmt: skip
    assert result.exit_code == 0, result.output
    rrd = tmp_path / "atlas.rrd"
    result = runner.invoke(app, ["rollout", str(run_dir), "--rrd", str(rrd), "--max-steps", "20"])
    assert result.exit_code == 0, result.output
    (recording,) = read_rrd(rrd)
    assert "world/robot/pelvis" in recording  # Atlas' root, not the Walker2d's torso
    assert "world/robot/torso" not in recording
    assert recording["world/robot/pelvis"]["step"][0] == 0

    pendulum = tmp_path / "pendulum"
    result = runner.invoke(app, ["run", "--env", "Pendulum-v1", *SMALL, "--steps", "200",
                                 "--start-steps", "100", "--eval-every", "200", "--no-progress",
                                 "--out", str(pendulum)])  # fmt: skip
    assert result.exit_code == 0, result.output
    result = runner.invoke(app, ["rollout", str(pendulum), "--rrd", str(tmp_path / "p.rrd")])
    assert result.exit_code == 2
    assert "not a bipedbench robot env" in result.output
