"""`bipedbench run / eval / agents`: smoke runs, run-directory contents, bad input."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import torch
from typer.testing import CliRunner

from bipedbench.cli import app

runner = CliRunner()
QUICK = ["--steps", "600", "--start-steps", "200", "--eval-every", "300", "--eval-episodes", "1"]
SMALL_NETS = {
    "td3": ["--hidden-sizes", "16,16"],
    "atd3": ["--hidden-sizes", "16,16", "--beta", "0.2"],
    "atd3_rnn": ["--actor-gru", "16", "--actor-hidden", "16", "--critic-gru", "16"],
}
SMALL_NETS["atd3_rnn"] += ["--critic-action", "8", "--critic-hidden", "16"]


def bipedbench(*args: str) -> tuple[int, str]:
    result = runner.invoke(app, [str(a) for a in args])
    return result.exit_code, result.output


def run_ok(out: Path, *args: str) -> str:
    code, output = bipedbench("run", *args, "--out", out, "--no-progress", "--threads", "1")
    assert code == 0, output
    return output


@pytest.mark.parametrize("agent", ["td3", "atd3", "atd3_rnn"])
def test_run_on_pendulum_writes_a_complete_run_dir(agent: str, tmp_path: Path) -> None:
    out = tmp_path / "run"
    output = run_ok(out, "--env", "Pendulum-v1", "--agent", agent, *QUICK, *SMALL_NETS[agent])
    assert "best evaluation" in output
    config = json.loads((out / "config.json").read_text())
    assert config["run"]["agent"] == agent and config["gym_id"] == "Pendulum-v1"
    assert config["run"]["train"]["steps"] == 600 and config["run"]["train"]["expl_noise"] == 0.1
    assert {"torch", "gymnasium", "numpy"} <= set(config["versions"]) and "git_commit" in config
    evaluations = (out / "evaluations.csv").read_text().splitlines()
    header = evaluations[0].split(",")
    assert header[:5] == ["step", "mean_return", "std_return", "mean_length", "min_return"]
    assert "wall_time" in header and [r.split(",")[0] for r in evaluations[1:]] == ["300", "600"]
    train_header = (out / "train.csv").read_text().splitlines()[0].split(",")
    assert {"return", "env_return", "critic_loss", "actor_loss", "q_mean"} <= set(train_header)
    best = torch.load(out / "best_policy.pt", weights_only=True)
    assert "actor" in best["agent"]
    assert json.loads((out / "checkpoints" / "latest.json").read_text())["step"] == 600

    code, output = bipedbench("eval", out, "--episodes", "2", "--json")
    assert code == 0, output
    result = json.loads(output)
    assert result["episodes"] == 2 and result["env"] == "Pendulum-v1"
    code, output = bipedbench("eval", out, "--episodes", "1", "--policy", "last")
    assert code == 0 and "last policy (step 600)" in output, output


def test_run_on_gymnasium_walker2d_logs_reward_terms(tmp_path: Path) -> None:
    out = tmp_path / "walker"
    run_ok(out, "--env", "Walker2d-v5", "--agent", "td3", *QUICK, *SMALL_NETS["td3"])
    header = (out / "train.csv").read_text().splitlines()[0].split(",")
    assert {"env_reward_forward", "env_reward_ctrl", "env_reward_survive"} <= set(header)
    code, output = bipedbench("eval", out, "--episodes", "1")
    assert code == 0 and "Walker2d-v5" in output, output


BACKEND_ROBOT = [(b, r) for b in ("pybullet", "mujoco") for r in ("walker2d", "atlas")]


@pytest.mark.parametrize("agent", ["td3", "atd3", "atd3_rnn"])
@pytest.mark.parametrize(("backend", "robot"), BACKEND_ROBOT)
def test_run_on_every_backend_and_robot(
    backend: str, robot: str, agent: str, tmp_path: Path
) -> None:
    from bipedbench.envs import env_id

    out = tmp_path / "run"
    args = ["--backend", backend, "--robot", robot, "--agent", agent, *SMALL_NETS[agent]]
    run_ok(
        out,
        *args,
        "--steps",
        "1000",
        "--start-steps",
        "500",
        "--eval-every",
        "500",
        "--eval-episodes",
        "1",
    )
    config = json.loads((out / "config.json").read_text())
    assert config["gym_id"] == env_id(robot, backend)
    assert config["run"]["train"]["expl_noise"] == (0.2 if robot == "atlas" else 0.1)
    other = "mujoco" if backend == "pybullet" else "pybullet"
    code, output = bipedbench("eval", out, "--backend", other, "--episodes", "1")
    assert code == 0, output


def test_paper_defaults_are_resolved(tmp_path: Path) -> None:
    """Default steps/noise: 300k and 0.1 (walker2d or --env), 1M and 0.2 for atlas."""
    from bipedbench.training import TrainConfig

    assert TrainConfig().resolved("walker2d").steps == 300_000
    atlas = TrainConfig().resolved("atlas")
    assert (atlas.steps, atlas.expl_noise, atlas.checkpoint_every) == (1_000_000, 0.2, 5_000)
    assert (atlas.start_steps, atlas.eval_every, atlas.eval_episodes) == (10_000, 5_000, 10)
    assert (atlas.batch_size, atlas.buffer_size) == (100, 1_000_000)


def test_agents_command_lists_builtins() -> None:
    code, output = bipedbench("agents")
    assert code == 0 and all(name in output for name in ("td3", "atd3", "atd3_rnn"))
    code, output = bipedbench("agents", "atd3_rnn")
    assert code == 0 and "--window" in output and "--critic-gru" in output
    code, output = bipedbench("agents", "nope")
    assert code != 0 and "unknown agent 'nope'" in output


# --- bad input: a clear error, exit code ≠ 0, nothing created or lost ------------------

PENDULUM = ["--env", "Pendulum-v1", "--agent", "td3", *QUICK]

BAD_RUNS = [
    (["--agent", "sac", "--env", "Pendulum-v1"], "unknown agent 'sac'"),
    (["--backend", "gazebo"], "'gazebo' is not one of 'mujoco', 'pybullet'"),
    (["--robot", "cassie"], "Invalid value for '--robot'"),
    ([*PENDULUM, "--steps", "-5"], "steps must be a positive integer"),
    ([*PENDULUM, "--steps", "0"], "steps must be a positive integer"),
    ([*PENDULUM, "--eval-episodes", "0"], "eval_episodes must be a positive"),
    ([*PENDULUM, "--start-steps", "-1"], "start_steps must be ≥ 0"),
    ([*PENDULUM, "--expl-noise", "-0.1"], "expl_noise must be ≥ 0"),
    ([*PENDULUM, "--batch-size", "0"], "batch_size must be a positive"),
    ([*PENDULUM, "--buffer-size", "10"], "buffer_size (10) must be ≥ batch_size"),
    ([*PENDULUM, "--actor-lr", "fast"], "actor_lr must be a number"),
    ([*PENDULUM, "--hidden-sizes", "a,b"], "hidden_sizes must be an integer"),
    ([*PENDULUM, "--policy-delay", "1.5"], "policy_delay must be an integer"),
    ([*PENDULUM, "--beta", "0.1"], "no such option: --beta"),
    ([*PENDULUM, "--stepz", "10"], "no such option: --stepz"),
    ([*PENDULUM, "--tau"], "option --tau needs a value"),
    (["--env", "Pendulum-v1", "--agent", "atd3", "--beta", "0.7"], "(--beta) must be in [0, 0.5)"),
    (["--env", "CartPole-v1", "--agent", "td3"], "action space must be a 1-D Box"),
    (["--env", "NoSuchEnv-v0"], "cannot create environment 'NoSuchEnv-v0'"),
    (["--env", "Pendulum-v1", "--backend", "mujoco"], "--env replaces --backend/--robot"),
    ([*PENDULUM, "--reward", "no-such-reward-spec+42"], "reward"),
    ([*PENDULUM, "--threads", "0"], "--threads must be positive"),
    ([*PENDULUM, "--threads", "many"], "--threads must be a positive integer or auto"),
    ([*PENDULUM, "--matmul-precision", "fp16"], "Invalid value for '--matmul-precision'"),
]


@pytest.mark.parametrize(("args", "message"), BAD_RUNS, ids=[" ".join(a) for a, _ in BAD_RUNS])
def test_bad_run_input_is_a_clear_error(args: list[str], message: str, tmp_path: Path) -> None:
    out = tmp_path / "run"
    code, output = bipedbench("run", *args, "--out", out, "--no-progress")
    assert code != 0
    assert message in output, output
    assert "Traceback" not in output
    assert not out.exists()


def test_cuda_request_without_cuda_is_a_clear_error(tmp_path: Path) -> None:
    if torch.cuda.is_available():
        pytest.skip("CUDA is available here")
    code, output = bipedbench("run", *PENDULUM, "--device", "cuda", "--out", tmp_path / "r")
    assert code != 0 and "CUDA is not available" in output


def test_existing_run_dir_is_never_overwritten(tmp_path: Path) -> None:
    out = tmp_path / "run"
    out.mkdir()
    (out / "notes.txt").write_text("precious")
    code, output = bipedbench("run", *PENDULUM, "--out", out, "--no-progress")
    assert code != 0 and "already exists" in output and "--resume" in output
    assert [p.name for p in out.iterdir()] == ["notes.txt"]
    assert (out / "notes.txt").read_text() == "precious"


def test_bad_resume_and_eval_input(tmp_path: Path) -> None:
    out = tmp_path / "run"
    run_ok(out, *PENDULUM, *SMALL_NETS["td3"])
    before = {p.name: p.read_bytes() for p in out.iterdir() if p.is_file()}

    code, output = bipedbench("run", "--resume", out, "--seed", "3")
    assert code != 0 and "only --steps" in output and "--seed" in output
    code, output = bipedbench("run", "--resume", tmp_path / "nothing")
    assert code != 0 and "not a bipedbench run directory" in output
    code, output = bipedbench("run", "--resume", out, "--steps", "600", "--no-progress")
    assert code == 0 and "finished" in output

    code, output = bipedbench("eval", out, "--episodes", "0")
    assert code != 0 and "--episodes must be positive" in output
    code, output = bipedbench("eval", out, "--policy", "worst")
    assert code != 0 and "'best' or 'last'" in output
    code, output = bipedbench("eval", out, "--env", "MountainCarContinuous-v0")
    assert code != 0 and "does not fit" in output

    assert {p.name: p.read_bytes() for p in out.iterdir() if p.is_file()} == before

    broken = tmp_path / "broken"
    broken.mkdir()
    for name in ("config.json", "best_policy.json", "best_policy.pt"):
        (broken / name).write_bytes((out / name).read_bytes())
    (broken / "best_policy.pt").write_bytes(b"garbage")
    code, output = bipedbench("eval", broken)
    assert code != 0 and "corrupt" in output and "Traceback" not in output
    (broken / "config.json").write_text('{"run": {"agent": "td3", "train": {"steps": "many"}}}')
    code, output = bipedbench("eval", broken)
    assert code != 0 and "steps must be an integer" in output
    (broken / "config.json").write_text("{not json")
    code, output = bipedbench("run", "--resume", broken)
    assert code != 0 and "not valid JSON" in output


def test_resume_extends_a_finished_run_like_a_longer_run(tmp_path: Path) -> None:
    args = [*PENDULUM, *SMALL_NETS["td3"]]
    run_ok(tmp_path / "short", *args)
    code, output = bipedbench(
        "run", "--resume", tmp_path / "short", "--steps", "900", "--no-progress", "--threads", "1"
    )
    assert code == 0, output
    run_ok(tmp_path / "long", *[a if a != "600" else "900" for a in args])

    def rows(run: str) -> list[list[str]]:
        lines = (tmp_path / run / "evaluations.csv").read_text().splitlines()
        return [line.split(",")[:-1] for line in lines]  # without wall_time

    assert rows("short") == rows("long")
    assert [r[0] for r in rows("long")] == ["step", "300", "600", "900"]


def test_a_run_again_from_its_config_json_is_the_same_run(tmp_path: Path) -> None:
    """`run --config RUN/config.json` trains the saved config again: the same curves."""
    run_ok(tmp_path / "first", *PENDULUM, *SMALL_NETS["td3"])
    code, output = bipedbench("run", "--config", tmp_path / "first" / "config.json", "--out",
                              tmp_path / "again", "--no-progress", "--threads", "1")  # fmt: skip
    assert code == 0, output

    def rows(run: str) -> list[list[str]]:
        lines = (tmp_path / run / "evaluations.csv").read_text().splitlines()
        return [line.split(",")[:-1] for line in lines]  # without wall_time

    assert rows("first") == rows("again") and len(rows("first")) == 3
    first, again = (json.loads((tmp_path / r / "config.json").read_text())["run"]
                    for r in ("first", "again"))  # fmt: skip
    assert first == again
    code, output = bipedbench("run", "--config", tmp_path / "first" / "config.json", "--seed",
                              "4", "--out", tmp_path / "x")  # fmt: skip
    assert code == 1 and "only --out, --threads, --seeds" in output and "--seed" in output
    (tmp_path / "bad.json").write_text('{"agent": "td3", "train": {"steps": -5}}')
    code, output = bipedbench("run", "--config", tmp_path / "bad.json", "--out", tmp_path / "y")
    assert code == 1 and "steps must be a positive integer" in output
    assert not (tmp_path / "x").exists() and not (tmp_path / "y").exists()


def test_tensorboard_events_hold_the_csv_scalars(tmp_path: Path) -> None:
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    out = tmp_path / "run"
    run_ok(
        out, "--env", "Pendulum-v1", "--agent", "td3", *QUICK, *SMALL_NETS["td3"], "--tensorboard"
    )
    events = EventAccumulator(str(out / "tensorboard"))
    events.Reload()
    evals = (out / "evaluations.csv").read_text().splitlines()
    header, rows = evals[0].split(","), [r.split(",") for r in evals[1:]]
    logged = events.Scalars("eval/mean_return")
    assert [e.step for e in logged] == [int(r[0]) for r in rows] == [300, 600]
    column = header.index("mean_return")
    for event, row in zip(logged, rows, strict=True):
        assert event.value == pytest.approx(float(row[column]), rel=1e-6)
    train = (out / "train.csv").read_text().splitlines()
    assert len(events.Scalars("train/return")) == len(train) - 1
    assert "train/critic_loss" in events.Tags()["scalars"]
