"""Training loop: reward shaping contract, determinism, checkpoints and exact resume."""

from __future__ import annotations

import csv
import dataclasses
import os
import signal
import subprocess
import sys
import time
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from bipedbench.rewards.shaping import DefaultReward, ShapedStep
from bipedbench.rewards.spec import make_shaper, parse_reward_spec
from bipedbench.training import EnvConfig, RunConfig, TrainConfig, Trainer
from bipedbench.training.checkpoint import CheckpointError, load_checkpoint

TINY = {"hidden_sizes": [16, 16]}


def short_run(**train: Any) -> RunConfig:
    settings = dict(steps=1200, start_steps=400, eval_every=400, eval_episodes=2, seed=3)
    settings.update(train)
    return RunConfig(
        agent=train.pop("agent", "td3"),
        agent_config=TINY,
        train=TrainConfig(**{k: v for k, v in settings.items() if k != "agent"}),
        env=EnvConfig(None, None, "Pendulum-v1"),
    )


def table(path: Path, drop: tuple[str, ...] = ("wall_time", "steps_per_s")) -> list[dict]:
    with path.open() as f:
        return [{k: v for k, v in row.items() if k not in drop} for row in csv.DictReader(f)]


class ScriptedShaper:
    """+1 per step; every 3rd step +10 to the two steps before; ends episodes after 7 steps;
    +100 to step 0 at the episode end."""

    def __init__(self) -> None:
        self.env_rewards: list[list[float]] = []

    def reset(self) -> None:
        self.env_rewards.append([])

    def step(self, env_reward: float, info: Mapping[str, Any]) -> ShapedStep:
        episode = self.env_rewards[-1]
        episode.append(env_reward)
        t = len(episode) - 1
        corrections = (np.zeros(0, np.int64), np.zeros(0))
        if t % 3 == 2:
            corrections = (np.array([t - 2, t - 1]), np.array([10.0, 10.0]))
        return ShapedStep(env_reward + 1.0, corrections, terminate=t == 6, terms={"bonus": 1.0})

    def end_episode(self) -> tuple[np.ndarray, np.ndarray]:
        return np.array([0]), np.array([100.0])


def test_shaper_rewards_corrections_and_termination(tmp_path: Path) -> None:
    trainer = Trainer(short_run(steps=70, start_steps=1000, eval_every=70, eval_episodes=1))
    shaper = ScriptedShaper()
    trainer.shaper = shaper
    trainer.start(tmp_path / "run")
    trainer.run(progress=False)
    buffer = trainer.buffer
    assert len(shaper.env_rewards) == 10 and buffer.next_id == 80  # 10 × (7 + 1) observations
    for e, env_rewards in enumerate(shaper.env_rewards):
        ids = np.arange(e * 8, e * 8 + 7)
        expected = np.array(env_rewards) + 1.0
        expected[[0, 1, 3, 4]] += 10.0  # corrections at steps 2 and 5
        expected[0] += 100.0
        np.testing.assert_allclose(buffer.reward[ids], expected, rtol=1e-6)
        assert buffer.terminated[ids].tolist() == [False] * 6 + [True]  # shaper's termination
    rows = table(tmp_path / "run" / "train.csv")
    assert [int(r["length"]) for r in rows] == [7] * 10
    assert all(float(r["term_bonus"]) == 7.0 for r in rows)
    first = rows[0]
    expected_return = float(first["env_return"]) + 7 + 40 + 100
    assert float(first["return"]) == pytest.approx(expected_return)


def test_reward_spec_accepts_default() -> None:
    assert isinstance(make_shaper(parse_reward_spec("default")), DefaultReward)
    with pytest.raises(ValueError):
        parse_reward_spec("no-such-reward-term+42")


def test_same_seed_gives_the_same_evaluation_table(tmp_path: Path) -> None:
    for name in ("a", "b"):
        trainer = Trainer(short_run())
        trainer.start(tmp_path / name)
        trainer.run(progress=False)
    a, b = table(tmp_path / "a" / "evaluations.csv"), table(tmp_path / "b" / "evaluations.csv")
    assert [r["step"] for r in a] == ["400", "800", "1200"]
    assert a == b
    assert table(tmp_path / "a" / "train.csv") == table(tmp_path / "b" / "train.csv")
    trainer = Trainer(short_run(seed=4))
    trainer.start(tmp_path / "c")
    trainer.run(progress=False)
    assert table(tmp_path / "c" / "evaluations.csv") != a


class Crash(Exception):
    pass


def test_resume_after_a_crash_reproduces_the_run(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    config = short_run(agent="atd3_rnn", checkpoint_every=300)
    config.agent_config = {"actor_gru": 8, "actor_hidden": 8, "critic_gru": 8, "critic_hidden": 8}
    reference = Trainer(config)
    reference.start(tmp_path / "ref")
    reference.run(progress=False)

    crashing = Trainer(config)
    crashing.start(tmp_path / "run")
    evaluate = Trainer._evaluate

    def evaluate_then_crash(self: Trainer) -> None:
        evaluate(self)
        if self.state.step == 800:  # after the checkpoint at step 400 and two evaluation rows
            raise Crash

    monkeypatch.setattr(Trainer, "_evaluate", evaluate_then_crash)
    with pytest.raises(Crash):
        crashing.run(progress=False)
    monkeypatch.undo()
    _, meta = load_checkpoint(tmp_path / "run")
    assert meta["step"] == 400
    assert len(table(tmp_path / "run" / "evaluations.csv")) == 2  # 400 and 800

    resumed = Trainer(config)
    resumed.resume(tmp_path / "run")
    assert resumed.state.step == 400
    resumed.run(progress=False)
    for name in ("evaluations.csv", "train.csv"):
        assert table(tmp_path / "run" / name) == table(tmp_path / "ref" / name)


def test_resume_after_kill_reproduces_the_run(tmp_path: Path) -> None:
    """A real SIGKILL of `bipedbench run`, then `--resume`: same table as without the kill."""
    args = ["--env", "Pendulum-v1", "--agent", "td3", "--hidden-sizes", "16,16", "--seed", "1"]
    args += ["--steps", "2000", "--start-steps", "200", "--eval-every", "250"]
    args += ["--eval-episodes", "2", "--checkpoint-every", "200", "--threads", "1"]
    cli = [sys.executable, "-m", "bipedbench.cli", "run", "--no-progress", *args]
    subprocess.run([*cli, "--out", str(tmp_path / "ref")], check=True, capture_output=True)

    proc = subprocess.Popen([*cli, "--out", str(tmp_path / "run")], stderr=subprocess.PIPE)
    latest = tmp_path / "run" / "checkpoints" / "latest.json"
    deadline = time.monotonic() + 120
    while not latest.exists() and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.02)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    assert proc.returncode == -signal.SIGKILL, "the run finished before it could be killed"
    assert len(table(tmp_path / "run" / "evaluations.csv")) < 8

    resumed = subprocess.run(
        [
            sys.executable,
            "-m",
            "bipedbench.cli",
            "run",
            "--resume",
            str(tmp_path / "run"),
            "--no-progress",
            "--threads",
            "1",
        ],
        capture_output=True,
        text=True,
    )
    assert resumed.returncode == 0, resumed.stderr
    assert "Resuming" in resumed.stdout
    reference = table(tmp_path / "ref" / "evaluations.csv")
    assert len(reference) == 8
    assert table(tmp_path / "run" / "evaluations.csv") == reference


def test_corrupt_checkpoint_is_a_clear_error(tmp_path: Path) -> None:
    trainer = Trainer(short_run(steps=400, start_steps=200, eval_every=200))
    trainer.start(tmp_path / "run")
    trainer.run(progress=False)
    (ckpt,) = (tmp_path / "run" / "checkpoints").glob("step_*.pt")
    ckpt.write_bytes(ckpt.read_bytes()[:1000])
    with pytest.raises(CheckpointError, match="corrupt"):
        Trainer(short_run(steps=400, start_steps=200, eval_every=200)).resume(tmp_path / "run")


def test_trainer_applies_the_compute_settings() -> None:
    import torch

    def denormal() -> float:
        return (torch.tensor([1e-39]) * 1.0).item()  # 1e-39 is a denormal float32

    try:
        Trainer(dataclasses.replace(short_run(), flush_denormal=False, matmul_precision="medium"))
        assert denormal() != 0.0
        assert torch.get_float32_matmul_precision() == "medium"
        Trainer(short_run())  # the defaults
        assert denormal() == 0.0
        assert torch.get_float32_matmul_precision() == "highest"
    finally:
        torch.set_flush_denormal(False)
        torch.set_float32_matmul_precision("highest")


def test_unknown_matmul_precision_in_a_saved_config_is_a_clear_error() -> None:
    config = RunConfig.from_dict({**short_run().to_dict(), "matmul_precision": "fp8"})
    with pytest.raises(ValueError, match="matmul_precision must be one of highest, high, medium"):
        Trainer(config)


def test_auto_threads_logs_the_measured_count(tmp_path: Path) -> None:
    import torch

    from bipedbench.training.threads import candidate_counts, usable_cores

    before = torch.get_num_threads()
    try:
        trainer = Trainer(short_run(steps=900), threads="auto")
        trainer.start(tmp_path / "run")
        trainer.run(progress=False)
    finally:
        torch.set_num_threads(before)
    assert trainer.tuner is not None and set(trainer.tuner.timings) == set(
        candidate_counts(usable_cores())
    )
    rows = [r for r in table(tmp_path / "run" / "train.csv") if int(r["updates"]) > 0]
    assert rows and all(int(r["threads"]) in candidate_counts(usable_cores()) for r in rows)
    assert int(rows[-1]["threads"]) == trainer.tuner.current


def test_eta_comes_from_the_learning_rate_not_the_random_phase() -> None:
    from bipedbench.training.progress import LearningEta

    eta = LearningEta(total=1000, done=0, start_steps=100)
    assert eta.seconds_left(90, now=1.0) is None  # random steps say nothing about learning
    eta.update(100, now=10.0)
    assert eta.seconds_left(100, now=10.0) is None
    assert eta.seconds_left(300, now=20.0) == pytest.approx((1000 - 300) / 20.0)
    resumed = LearningEta(total=1000, done=500, start_steps=100, now=0.0)  # timed from here
    assert resumed.seconds_left(600, now=10.0) == pytest.approx(40.0)
