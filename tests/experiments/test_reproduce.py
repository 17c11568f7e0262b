"""`bipedbench reproduce paper` at tiny budgets: the run set, resume after a kill, the
report; `bipedbench report` on its own."""

from __future__ import annotations

import csv
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from typer.testing import CliRunner

from bipedbench.cli import app
from bipedbench.cli.train import run_flag_overrides
from bipedbench.experiments.reproduce import Job, job_command, paper_specs, run_config, run_state
from bipedbench.training.config import parse_seeds, read_config_file

TINY = "--start-steps 150 --eval-every 150 --eval-episodes 1 --hidden-sizes 8,8"
TINY += " --checkpoint-every 150"


def test_seed_lists_and_bad_input():
    assert parse_seeds("3") == [0, 1, 2]
    assert parse_seeds("0,3,7") == [0, 3, 7]
    assert parse_seeds("2-4,9") == [2, 3, 4, 9]
    for bad in ("a", "1,1", "3-x", "0"):
        with pytest.raises(ValueError, match="--seeds"):
            parse_seeds(bad)
    with pytest.raises(ValueError, match="unknown method"):
        paper_specs(Path("x"), "walker2d", "pybullet", [0], ["sac"])


def test_the_paper_table_is_four_methods_at_the_paper_budget(tmp_path):
    specs = paper_specs(tmp_path, "walker2d", "pybullet", [0, 1])
    assert [s.method for s in specs[::2]] == ["td3_rd", "td3_gait", "atd3_gait", "atd3_rnn_gait"]
    first = specs[0].config
    assert (first.env.backend, first.env.robot, first.agent, first.reward) == (
        "pybullet", "walker2d", "td3", "paper_rd")  # fmt: skip
    assert (first.train.seed, first.train.steps, specs[1].config.train.seed) == (0, 300_000, 1)
    assert paper_specs(tmp_path, "atlas", "mujoco", [0])[0].steps == 1_000_000
    with_q = paper_specs(tmp_path, "walker2d", "pybullet", [0], q_error=True)
    assert [s.method for s in with_q] == [*(s.method for s in specs[::2]), "atd3_rd", "atd3_rnn_rd"]
    assert [s.config.train.q_error for s in with_q] == [True, False, False, False, True, True]
    assert specs[3].run_dir == tmp_path / "td3_gait" / "s1"


def test_a_run_of_a_set_is_the_run_its_flags_describe(tmp_path):
    """A run set's config (built as data, overrides from --run-args) is the config that
    `bipedbench run` with the same flags trains with, field for field."""
    from bipedbench.training.loop import Trainer

    flags = ["--backend", "pybullet", "--robot", "walker2d", "--agent", "td3", "--reward",
             "paper_rd", "--seed", "1", "--steps", "300", *TINY.split()]  # fmt: skip
    out = tmp_path / "by-flags"
    result = CliRunner().invoke(app, ["run", *flags, "--out", str(out), "--no-progress",
                                      "--threads", "1"])  # fmt: skip
    assert result.exit_code == 0, result.output
    by_flags = read_config_file(out / "config.json")
    config = run_config("td3", "paper_rd", "pybullet", "walker2d", 1, 300,
                        overrides=run_flag_overrides(TINY.split()))  # fmt: skip
    assert Trainer(config, 1).config == by_flags
    # The command that starts it names the config written beside its log, nothing else.
    spec = paper_specs(tmp_path / "set", "walker2d", "pybullet", [1], ["td3_rd"], 300,
                       run_flag_overrides(TINY.split()))[0]  # fmt: skip
    command = job_command(Job((spec,), "new"))
    assert command[command.index("--config") + 1] == str(spec.log.with_suffix(".run.json"))
    assert read_config_file(spec.log.with_suffix(".run.json")) == spec.config == config
    refused = (("--seed 3", "set by the run set"), ("--threads 2", "set by the run set"),
               ("--eval-every", "needs a value"), ("--no-such 1", "agent td3"))  # fmt: skip
    for bad, match in refused:
        with pytest.raises(ValueError, match=match):
            run_config("td3", "paper_rd", "pybullet", "walker2d", 0,
                       overrides=run_flag_overrides(bad.split()))  # fmt: skip


def _reproduce(root: Path, steps: int) -> list[str]:
    return [
        sys.executable, "-m", "bipedbench.cli", "reproduce", "paper",
        "--methods", "td3_rd,td3_gait", "--seeds", "1", "--steps", str(steps),
        "--out", str(root), "--jobs", "2", "--run-args", TINY, "--similarity-episodes", "1",
    ]  # fmt: skip


def test_reproduce_resumes_after_a_kill_and_writes_the_report(tmp_path):
    root = tmp_path / "paper"
    proc = subprocess.Popen(
        _reproduce(root, 900), stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
        start_new_session=True,
    )  # fmt: skip
    checkpoint = root / "td3_rd" / "s0" / "checkpoints" / "latest.json"
    deadline = time.monotonic() + 120
    while not checkpoint.exists() and time.monotonic() < deadline:
        time.sleep(0.1)
    assert checkpoint.exists(), "the first run never checkpointed"
    os.killpg(proc.pid, signal.SIGKILL)  # the whole process group, as a lost session would
    proc.wait()
    specs = paper_specs(root, "walker2d", "pybullet", [0], ["td3_rd", "td3_gait"], 900)
    assert run_state(specs[0]) == "resume"
    done = subprocess.run(_reproduce(root, 900), capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stdout + done.stderr
    assert f"resuming: {specs[0].run_dir}" in done.stdout
    assert all(run_state(s) == "finished" for s in specs)
    with (specs[0].run_dir / "evaluations.csv").open() as f:
        steps = [int(r["step"]) for r in csv.DictReader(f)]
    assert steps == [150, 300, 450, 600, 750, 900], "resumed where it stopped, nothing twice"
    report = (root / "report" / "report.md").read_text()
    assert "TD3 + r^d |" in report and "TD3 + r^d + r̂^g" in report
    assert "| 1592.06 ± 578.32 at 300,000 steps |" in report, (
        "the paper's number as a reference (its simulator)"
    )
    assert "## Gait similarity to humans" in report
    assert (root / "report" / "learning_curves.png").stat().st_size > 10_000
    again = subprocess.run(_reproduce(root, 900), capture_output=True, text=True, timeout=300)
    assert again.returncode == 0 and again.stdout.count("finished: ") == 2, again.stdout


def test_report_command_on_runs(tmp_path):
    runner = CliRunner()
    dirs = []
    for seed, backend in ((0, "mujoco"), (1, "mujoco"), (2, "pybullet")):
        run = tmp_path / f"s{seed}"
        args = ["run", "--backend", backend, "--agent", "td3", "--reward", "paper_rd"]
        args += ["--seed", str(seed), "--steps", "300", *TINY.split(), "--no-progress"]
        args += ["--threads", "1", "--out", str(run)]
        assert runner.invoke(app, args).exit_code == 0
        dirs.append(str(run))
    result = runner.invoke(app, ["report", *dirs, "--out", str(tmp_path / "rep")])
    assert result.exit_code == 0, result.output
    text = (tmp_path / "rep" / "report.md").read_text()
    assert "| bipedbench/Walker2d-mujoco-v2 | TD3 + r^d | 2 (2) | 300 |" in text
    assert "| bipedbench/Walker2d-pybullet-v2 | TD3 + r^d | 1 (1) | 300 |" in text
    assert "0/2" in text, "walking seeds"
    # The paper's figure is PyBullet's: beside a MuJoCo row it says so.
    mujoco_row, pybullet_row = (next(r for r in text.splitlines() if f"-{b}-v2 |" in r)
                                for b in ("mujoco", "pybullet"))  # fmt: skip
    assert mujoco_row.endswith("| 1592.06 ± 578.32 (PyBullet) at 300,000 steps |"), (
        "a tiny run: the paper's budget said"
    )
    assert pybullet_row.endswith("| 1592.06 ± 578.32 at 300,000 steps |")
    # The similarity table names the simulator when the runs are on more than one.
    from bipedbench.experiments.report import _similarity_md, read_run

    joints = {k: {"cosine": 0.5, "dtw_deg": 3.0} for k in ("hip", "knee", "ankle")}
    data = {"joints": joints, "score": 0.5, "cadence_steps_per_min": 100.0, "speed_m_per_s": 1.2}
    runs = [read_run(d) for d in dirs]
    mixed = _similarity_md(runs, {d: data for d in dirs}, "walker2d")
    assert "| seed | trained on |" in mixed and "| TD3 + r^d | 2 | pybullet | 0.500 |" in mixed
    same = _similarity_md(runs[:2], {d: data for d in dirs}, "walker2d")
    assert "trained on" not in same and "| TD3 + r^d | 1 | 0.500 | — |" in same
    # the authors' measure beside the suite's, when the analysis has it
    both = _similarity_md(runs[:2], {d: {**data, "authors": {"score": 0.25}} for d in dirs},
                          "walker2d")  # fmt: skip
    assert (
        "similarity, the authors' measure" in both and "| TD3 + r^d | 1 | 0.500 | 0.250 |" in both
    )
    bad = runner.invoke(app, ["report", str(tmp_path / "nothing")])
    assert bad.exit_code == 1 and "not a readable run directory" in bad.output


def test_sweep_runs_a_grid_resumably(tmp_path):
    root = tmp_path / "sweep"
    grid = tmp_path / "grid.toml"
    grid.write_text('[grid]\nagents = ["td3"]\nrewards = ["paper", "paper_rd"]\nseeds = [0]\n')
    args = ["sweep", "--grid", str(grid), "--backends", "mujoco", "--steps", "300"]
    args += ["--out", str(root), "--jobs", "2", "--run-args", TINY]
    result = CliRunner().invoke(app, args)
    assert result.exit_code == 0, result.output
    dirs = sorted(p.parent.parent.name for p in root.glob("*/s0/summary.json"))
    assert dirs == ["td3-paper-walker2d-mujoco", "td3-paper_rd-walker2d-mujoco"]
    assert (root / "report" / "report.md").is_file()
    again = CliRunner().invoke(app, args)
    assert again.exit_code == 0 and again.output.count("finished: ") == 2, again.output
    bad = CliRunner().invoke(app, ["sweep", "--agents", "sac", "--out", str(tmp_path / "b")])
    assert bad.exit_code == 1 and "unknown agent 'sac'" in bad.output


def _sweep(root: Path, *extra: str) -> list[str]:
    return [sys.executable, "-m", "bipedbench.cli", "sweep", "--backends", "mujoco",
            "--rewards", "paper_rd", "--seeds", "2", "--steps", "900", "--out", str(root),
            "--run-args", TINY, *extra]  # fmt: skip


def _kill_when_checkpointed(proc: subprocess.Popen, *checkpoints: Path, pid_of=None) -> None:
    deadline = time.monotonic() + 180
    while time.monotonic() < deadline and proc.poll() is None:
        if all(c.exists() for c in checkpoints):
            break
        time.sleep(0.1)
    assert all(c.exists() for c in checkpoints), "the runs never checkpointed"
    if pid_of is None:
        os.killpg(proc.pid, signal.SIGKILL)  # the whole sweep, as a lost session would
        proc.wait()
    else:
        os.kill(int(pid_of.read_text()), signal.SIGKILL)  # one Ray worker only


def test_batched_sweep_runs_seeds_in_one_process_and_resumes_after_a_kill(tmp_path):
    root = tmp_path / "sweep"
    cfg = root / "td3-paper_rd-walker2d-mujoco"
    args = _sweep(root, "--batch-seeds", "on", "--jobs", "1")
    proc = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            start_new_session=True)  # fmt: skip
    _kill_when_checkpointed(
        proc, *(cfg / f"s{seed}" / "checkpoints" / "latest.json" for seed in (0, 1))
    )
    done = subprocess.run(args, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stdout + done.stderr
    assert f"resuming: {cfg}/s{{0,1}}" in done.stdout, done.stdout
    log = (cfg / "seeds-0-1.log").read_text()
    assert "--seeds 0,1 --out" in log and "--resume" in log  # one process for both seeds
    for seed in (0, 1):
        with (cfg / f"s{seed}" / "evaluations.csv").open() as f:
            steps = [int(r["step"]) for r in csv.DictReader(f)]
        assert steps == [150, 300, 450, 600, 750, 900], "resumed where it stopped"


def test_ray_sweep_finishes_every_run_after_a_worker_is_killed(tmp_path):
    """A real local Ray cluster (2 CPUs); the worker running one run is SIGKILLed mid-run:
    Ray retries the task, which resumes the run from its checkpoint."""
    root = tmp_path / "sweep"
    cfg = root / "td3-paper_rd-walker2d-mujoco"
    args = _sweep(root, "--executor", "ray", "--jobs", "2", "--batch-seeds", "off")
    proc = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            start_new_session=True)  # fmt: skip
    try:
        checkpoint = cfg / "s0" / "checkpoints" / "latest.json"
        _kill_when_checkpointed(proc, checkpoint, pid_of=cfg / "s0.pid")
        output, _ = proc.communicate(timeout=600)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    assert proc.returncode == 0, output
    assert output.count("done: ") == 2, output
    log = (cfg / "s0.log").read_text()
    assert "--resume" in log, "the retried task resumed the killed run"
    for seed in (0, 1):
        with (cfg / f"s{seed}" / "evaluations.csv").open() as f:
            steps = [int(r["step"]) for r in csv.DictReader(f)]
        assert steps == [150, 300, 450, 600, 750, 900]


def test_the_atlas_table_runs_on_the_paper_s_robot_unless_told():
    from bipedbench.cli.train import run_flag_overrides
    from bipedbench.experiments.reproduce import table_overrides

    assert table_overrides("atlas", {}) == {}, "Atlas' table: the latest version, v2"
    assert table_overrides("atlas", run_flag_overrides(["--env-version", "v0"])) == {
        "env.version": "v0"
    }
    assert table_overrides("walker2d", None) == {}, "Walker2d's table: the latest version"


def test_reproduce_paper_on_atlas_resumes_after_a_kill(tmp_path):
    """The Atlas table from a fresh clone: its default simulator, the paper's 1M-step budget
    unless told, resumed after a kill, reported (the paper's Atlas column as reference)."""
    from bipedbench.experiments.reproduce import DEFAULT_BACKEND

    assert DEFAULT_BACKEND["atlas"] == "pybullet"
    assert paper_specs(tmp_path, "atlas", "pybullet", [0])[0].steps == 1_000_000
    root = tmp_path / "atlas"
    command = [
        sys.executable, "-m", "bipedbench.cli", "reproduce", "paper", "--robot", "atlas",
        "--methods", "td3_rd,atd3_gait", "--seeds", "1", "--steps", "600", "--out", str(root),
        "--jobs", "2", "--run-args", TINY, "--similarity-episodes", "1",
    ]  # fmt: skip
    proc = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            start_new_session=True)  # fmt: skip
    checkpoint = root / "td3_rd" / "s0" / "checkpoints" / "latest.json"
    deadline = time.monotonic() + 120
    while not checkpoint.exists() and time.monotonic() < deadline:
        time.sleep(0.1)
    assert checkpoint.exists(), "the first run never checkpointed"
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    specs = paper_specs(root, "atlas", "pybullet", [0], ["td3_rd", "atd3_gait"], 600)
    assert run_state(specs[0]) == "resume"
    done = subprocess.run(command, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stdout + done.stderr
    assert f"resuming: {specs[0].run_dir}" in done.stdout
    assert all(run_state(s) == "finished" for s in specs)
    config = (specs[0].run_dir / "config.json").read_text()
    assert '"gym_id": "bipedbench/Atlas-pybullet-v2"' in config, "the table's version"
    assert '"min_right_heel_strikes": 3' in config, "Atlas' walking thresholds are recorded"
    report = (root / "report" / "report.md").read_text()
    assert "bipedbench/Atlas-pybullet-v2" in report and "| 3117.75 ± 337.90" in report
