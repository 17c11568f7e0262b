"""The CLI as a user meets it: final checkpoints, budgets that cannot train, bad values named
by their flag, saved configs checked on resume and eval, unreadable weights."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from typer.testing import CliRunner

from bipedbench.cli import app

runner = CliRunner()
SMALL = ["--agent", "td3", "--hidden-sizes", "8,8", "--eval-episodes", "1", "--threads", "1"]


def run(out: Path, *args: str) -> str:
    result = runner.invoke(app, ["run", "--backend", "mujoco", *SMALL, "--no-progress",
                                 "--out", str(out), *args])  # fmt: skip
    assert result.exit_code == 0, result.output
    return result.output


def test_a_run_that_ends_mid_episode_checkpoints_and_can_be_extended(tmp_path):
    out = tmp_path / "run"
    run(out, "--steps", "250", "--start-steps", "100", "--eval-every", "250")
    latest = json.loads((out / "checkpoints" / "latest.json").read_text())
    assert latest["step"] == 250, "the final policy is checkpointed"
    result = runner.invoke(app, ["eval", str(out), "--policy", "last", "--episodes", "1"])
    assert result.exit_code == 0 and "last policy (step 250)" in result.output, result.output
    result = runner.invoke(app, ["run", "--resume", str(out), "--steps", "500", "--threads", "1",
                                 "--no-progress"])  # fmt: skip
    assert result.exit_code == 0, result.output
    assert json.loads((out / "summary.json").read_text())["steps"] == 500


def test_a_budget_that_cannot_train_is_warned_about(tmp_path):
    output = run(tmp_path / "run", "--steps", "200", "--eval-every", "200")
    assert "warning: --steps 200 ≤ --start-steps 10000" in output


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--actor-lr", "-1"], "(--actor-lr) must be > 0, got -1"),
        (["--hidden-sizes", "0"], "(--hidden-sizes) must be one or more sizes ≥ 1"),
        (["--gamma", "1.5"], "(--gamma) must be in [0, 1)"),
    ],
)
def test_bad_hyper_parameters_name_their_flag(tmp_path, args, message):
    result = runner.invoke(app, ["run", "--backend", "mujoco", "--agent", "td3", *args,
                                 "--out", str(tmp_path / "x")])  # fmt: skip
    assert result.exit_code == 1 and message in result.output, result.output
    assert not (tmp_path / "x").exists(), "nothing written"


def test_out_pointing_at_a_file_says_so(tmp_path):
    afile = tmp_path / "afile"
    afile.write_text("x")
    result = runner.invoke(app, ["run", *SMALL, "--out", str(afile)])
    assert result.exit_code == 1 and "is a file, not a directory" in result.output
    assert "--resume" not in result.output


@pytest.fixture(scope="module")
def trained(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("trained") / "run"
    run(out, "--steps", "200", "--start-steps", "100", "--eval-every", "200")
    return out


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (lambda c: c["run"]["env"].update(backend="pybullet"), "but the run trained on"),
        (lambda c: c["run"].update(matmul_precision="xx"), "matmul_precision must be one of"),
        (lambda c: c["run"].update(reward="rd+zzz"), "unknown reward term"),
        (lambda c: c["run"]["train"].update(eval_episodes=0), "eval_episodes must be a positive"),
        (lambda c: c["run"]["env"].update(robot="hopper"), "unknown robot 'hopper'"),
    ],
)
def test_an_edited_config_is_refused_on_resume_and_eval(trained, tmp_path, edit, message):
    import shutil

    run_dir = tmp_path / "copy"
    shutil.copytree(trained, run_dir)
    config = json.loads((run_dir / "config.json").read_text())
    edit(config)
    (run_dir / "config.json").write_text(json.dumps(config))
    for args in (["run", "--resume", str(run_dir), "--steps", "400"], ["eval", str(run_dir)]):
        result = runner.invoke(app, args)
        assert result.exit_code == 1 and message in result.output, (args, result.output)


def test_eval_rejects_a_negative_seed(trained):
    result = runner.invoke(app, ["eval", str(trained), "--seed", "-1"])
    assert result.exit_code == 2 and "--seed" in result.output
    assert "greater than or equal to 0" in " ".join(result.output.split())


@pytest.mark.parametrize(
    ("content", "message"), [(b"", "is empty (0 bytes)"), (b"garbage" * 10, "is corrupt or not")]
)
def test_unreadable_weights_are_a_clear_error(trained, tmp_path, content, message):
    import shutil

    run_dir = tmp_path / "copy"
    shutil.copytree(trained, run_dir)
    (run_dir / "best_policy.pt").write_bytes(content)
    result = runner.invoke(app, ["eval", str(run_dir)])
    assert result.exit_code == 1 and message in result.output, result.output
    assert "weights_only=False" not in result.output


def test_config_json_records_the_thread_count(trained):
    assert json.loads((trained / "config.json").read_text())["threads"] == 1


PENDULUM = ["--env", "Pendulum-v1", "--agent", "td3", "--hidden-sizes", "16,16", "--threads", "1"]


def test_the_last_step_is_evaluated_and_best_policy_is_the_argmax(tmp_path):
    """--steps not a multiple of --eval-every: the last step is evaluated too; best_policy
    is the argmax row of evaluations.csv, and `eval` reproduces its score exactly."""
    import csv

    out = tmp_path / "run"
    args = [*PENDULUM, "--steps", "700", "--start-steps", "200", "--eval-every", "300"]
    result = runner.invoke(app, ["run", *args, "--eval-episodes", "2", "--no-progress",
                                 "--out", str(out)])  # fmt: skip
    assert result.exit_code == 0, result.output
    with (out / "evaluations.csv").open() as f:
        rows = list(csv.DictReader(f))
    assert [int(r["step"]) for r in rows] == [300, 600, 700]
    best_row = max(rows, key=lambda r: float(r["mean_return"]))
    best = json.loads((out / "best_policy.json").read_text())
    assert best["step"] == int(best_row["step"])
    assert best["mean_return"] == float(best_row["mean_return"])
    result = runner.invoke(app, ["eval", str(out), "--episodes", "2", "--json"])
    assert result.exit_code == 0, result.output
    assert json.loads(result.output.strip().splitlines()[-1])["mean_return"] == pytest.approx(
        best["mean_return"], rel=1e-9
    )


def test_rollout_takes_a_policy_file(tmp_path):
    """`bipedbench rollout RUN/best_policy.pt` (a checkpoint file, not the run directory)."""
    out = tmp_path / "run"
    run(out, "--steps", "300", "--start-steps", "200", "--eval-every", "300")
    rrd = tmp_path / "best.rrd"
    result = runner.invoke(app, ["rollout", str(out / "best_policy.pt"), "--rrd", str(rrd),
                                 "--max-steps", "20"])  # fmt: skip
    assert result.exit_code == 0, result.output
    assert rrd.stat().st_size > 1000
    (step,) = (out / "checkpoints").glob("step_*.pt")
    result = runner.invoke(app, ["rollout", str(step), "--rrd", str(tmp_path / "last.rrd"),
                                 "--max-steps", "20"])  # fmt: skip
    assert result.exit_code == 0, result.output
    result = runner.invoke(app, ["rollout", str(out / "config.json"), "--rrd", str(rrd)])
    assert result.exit_code != 0 and "not a run's best_policy.pt" in result.output


def test_ctrl_c_exits_130_with_the_resume_command(tmp_path):
    """SIGINT (Ctrl-C) during training: exit status 130, and the exact command to resume."""
    import signal
    import subprocess
    import sys
    import time

    out = tmp_path / "run"
    cmd = [sys.executable, "-m", "bipedbench.cli", "run", *PENDULUM, "--steps", "20000",
           "--start-steps", "200", "--eval-every", "400", "--eval-episodes", "1",
           "--no-progress", "--out", str(out)]  # fmt: skip

    # A shell runs background jobs with SIGINT ignored, and a child inherits that: give the
    # run the default disposition, as a terminal's foreground process has.
    def default_sigint() -> None:
        signal.signal(signal.SIGINT, signal.SIG_DFL)

    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=default_sigint)  # fmt: skip
    latest = out / "checkpoints" / "latest.json"
    deadline = time.monotonic() + 120
    while not latest.exists() and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.05)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert f"bipedbench run --resume {out} --threads 1" in err
    resumed = subprocess.run(
        [sys.executable, "-m", "bipedbench.cli", "run", "--resume", str(out), "--steps", "1000",
         "--threads", "1", "--no-progress"], capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert resumed.returncode == 0 and "Resuming" in resumed.stdout, resumed.stderr


def test_run_help_lists_the_choices_without_type_markers_for_flags():
    from bipedbench.backends import BACKENDS
    from bipedbench.rewards.spec import NAMED_SPECS
    from bipedbench.robots.registry import ROBOTS

    result = runner.invoke(app, ["run", "--help"], terminal_width=200)
    assert result.exit_code == 0, result.output
    text = " ".join(result.output.split())
    assert f"--backend <{'|'.join(BACKENDS.names())}>" in text
    assert f"--robot <{'|'.join(ROBOTS.names())}>" in text
    assert "--matmul-precision <highest|high|medium>" in text
    for name, form in NAMED_SPECS.items():
        assert f"{name} = {form}" in text
    assert "td3, atd3, atd3_rnn or a plugin" in text
    assert "<bool>" not in text and "--progress / --no-progress" in text


@pytest.mark.parametrize("command", ["run", "eval", "rollout"])
def test_a_wrong_backend_or_robot_is_rejected_by_the_parser_naming_the_flag(command, tmp_path):
    args = [command] if command == "run" else [command, str(tmp_path)]
    for flag, value, choices in [("--backend", "gazebo", "'mujoco', 'pybullet'"),
                                 ("--robot", "cassie", "'atlas', 'walker2d'")]:  # fmt: skip
        result = runner.invoke(app, [*args, flag, value])
        assert result.exit_code == 2
        assert f"Invalid value for '{flag}'" in result.output and choices in result.output
    assert not any(tmp_path.iterdir())
