"""Batched seeds (training/batched.py): seed k of a batched run is the run with --seed k."""

from __future__ import annotations

import csv
import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest
import torch

from bipedbench.training import EnvConfig, RunConfig, TrainConfig, Trainer
from bipedbench.training.batched import BatchedTrainer
from bipedbench.training.checkpoint import load_checkpoint

SEEDS = [1, 2]
#: Relative parameter difference ‖θ_batched − θ_alone‖ / ‖θ_alone − θ_initial‖ allowed after
#: the first training rounds: float32 rounding that Adam amplifies (tests/agents/test_seed_stack.py
#: shows the arithmetic equal to 1e-15 in float64).
RELATIVE = 3e-2


def config(agent: str = "td3", **train) -> RunConfig:
    # Walker2d (MuJoCo): random episodes end at different lengths, so rounds mask seeds.
    settings = dict(
        steps=420, start_steps=250, eval_every=140, eval_episodes=1, checkpoint_every=10_000
    )
    settings.update(train)
    sizes = (
        {"hidden_sizes": [32, 32]}
        if agent != "atd3_rnn"
        else {"actor_gru": 16, "actor_hidden": 16, "critic_gru": 16, "critic_action": 8}
        | {"critic_hidden": 16}
    )
    return RunConfig(
        agent=agent,
        agent_config=sizes,
        train=TrainConfig(**settings),
        env=EnvConfig("mujoco", "walker2d", None),
        reward="paper",
    )


def rows(path: Path, drop=("wall_time", "steps_per_s", "seconds")) -> list[dict]:
    with path.open() as f:
        return [{k: v for k, v in r.items() if k not in drop} for r in csv.DictReader(f)]


def params(run_dir: Path) -> torch.Tensor:
    tensors, _ = load_checkpoint(run_dir)
    agent = tensors["agent"]
    return torch.cat([v.flatten() for m in ("actor", "q1", "q2") for v in agent[m].values()])


def initial_params(cfg: RunConfig) -> torch.Tensor:
    trainer = Trainer(cfg, threads=1)
    state = trainer.agent.state_dict()
    trainer.env.close()
    trainer.eval_env.close()
    return torch.cat([v.flatten() for m in ("actor", "q1", "q2") for v in state[m].values()])


@pytest.mark.parametrize("agent", ["td3", "atd3_rnn"])
def test_seed_k_of_a_batched_run_is_the_single_run_with_seed_k(agent: str, tmp_path: Path):
    cfg = config(agent)
    batched = BatchedTrainer(cfg, SEEDS, threads=1)
    batched.start(tmp_path / "batched")
    batched.run(progress=False)
    rounds = rows(tmp_path / "batched" / "batched.csv")
    assert rounds and any(float(r["waste"]) > 0 for r in rounds)  # seeds were masked
    for seed in SEEDS:
        single_cfg = dataclasses.replace(cfg, train=dataclasses.replace(cfg.train, seed=seed))
        single = Trainer(single_cfg, threads=1)
        single.start(tmp_path / f"single{seed}")
        single.run(progress=False)
        one, many = tmp_path / f"single{seed}", tmp_path / "batched" / f"s{seed}"
        train_one, train_many = rows(one / "train.csv"), rows(many / "train.csv")
        first = next(i for i, r in enumerate(train_one) if int(r["updates"]) > 0)
        # Same episodes up to and including the first one that is trained on (its update
        # metrics to float32 rounding)…
        assert train_many[:first] == train_one[:first]
        metrics = ("critic_loss", "actor_loss", "q_mean", "q_gap")
        a, b = train_many[first], train_one[first]
        assert {k: v for k, v in a.items() if k not in metrics} == {
            k: v for k, v in b.items() if k not in metrics
        }
        for key in metrics:
            if key in b:
                np.testing.assert_allclose(float(a[key]), float(b[key]), rtol=1e-3)
        # …so the same buffer contents up to the first update (checked in the checkpoint).
        ids = int(train_one[first]["step"]) + first + 1  # observations stored by then
        buf_one = load_checkpoint(one)[0]["buffer"]
        buf_many = load_checkpoint(many)[0]["buffer"]
        for key in ("obs", "action", "reward", "terminated"):
            assert torch.equal(buf_one[key][:ids], buf_many[key][:ids]), key
        # The evaluations before any update are identical, later ones close.
        eval_one, eval_many = rows(one / "evaluations.csv"), rows(many / "evaluations.csv")
        assert len(eval_one) == len(eval_many) == 3
        assert eval_many[0] == eval_one[0]
        for a, b in zip(eval_many[1:], eval_one[1:], strict=True):
            np.testing.assert_allclose(float(a["mean_return"]), float(b["mean_return"]), rtol=0.05)
        theta0 = initial_params(single_cfg)
        moved = (params(one) - theta0).norm()
        relative = float((params(many) - params(one)).norm() / moved)
        assert moved > 0.1 and relative < RELATIVE, relative
        assert (many / "summary.json").is_file() and (many / "best_policy.pt").is_file()


class Crash(Exception):
    pass


def test_a_crashed_batched_run_resumes_exactly(tmp_path: Path, monkeypatch) -> None:
    """Crash after the seeds checkpointed at different steps; resume: the same run."""
    cfg = config(steps=420, checkpoint_every=60)
    whole = BatchedTrainer(cfg, SEEDS, threads=1)
    whole.start(tmp_path / "whole")
    whole.run(progress=False)

    crashing = BatchedTrainer(cfg, SEEDS, threads=1)
    crashing.start(tmp_path / "part")
    evaluate = Trainer._evaluate

    def evaluate_then_crash(self: Trainer) -> None:
        evaluate(self)
        if self.state.step == 280:
            raise Crash

    monkeypatch.setattr(Trainer, "_evaluate", evaluate_then_crash)
    with pytest.raises(Crash):
        crashing.run(progress=False)
    monkeypatch.undo()
    steps = {s: load_checkpoint(tmp_path / "part" / f"s{s}")[1]["step"] for s in SEEDS}
    assert all(0 < step < 280 for step in steps.values())

    resumed = BatchedTrainer(cfg, SEEDS, threads=1)
    assert resumed.resume(tmp_path / "part") == []
    assert [t.state.step for t in resumed.trainers] == [steps[s] for s in SEEDS]
    resumed.run(progress=False)
    for seed in SEEDS:
        a, b = tmp_path / "whole" / f"s{seed}", tmp_path / "part" / f"s{seed}"
        assert rows(a / "evaluations.csv") == rows(b / "evaluations.csv")
        assert rows(a / "train.csv") == rows(b / "train.csv")
        assert torch.equal(params(a), params(b))
    again = BatchedTrainer(cfg, SEEDS, threads=1)
    assert again.resume(tmp_path / "part") == SEEDS  # finished: nothing left to do


def test_a_blown_up_seed_ends_its_episode_and_leaves_the_others_alone(tmp_path: Path) -> None:
    cfg = config(steps=300, start_steps=100, eval_every=300)
    batched = BatchedTrainer(cfg, SEEDS, threads=1)
    batched.start(tmp_path / "b")
    victim = batched.trainers[0].env.unwrapped
    original = victim.step
    calls = {"n": 0}

    def blow_up(action):
        calls["n"] += 1
        if calls["n"] == 150:  # mid-training: the integrator diverges
            victim.backend.physics.data.qvel[:] = np.nan
        return original(action)

    victim.step = blow_up
    batched.run(progress=False)
    blown = rows(tmp_path / "b" / "s1" / "train.csv")
    assert all(np.isfinite(float(r["return"])) for r in blown)
    single_cfg = dataclasses.replace(cfg, train=dataclasses.replace(cfg.train, seed=2))
    single = Trainer(single_cfg, threads=1)
    single.start(tmp_path / "alone")
    single.run(progress=False)
    other = rows(tmp_path / "b" / "s2" / "train.csv")
    alone = rows(tmp_path / "alone" / "train.csv")
    first = next(i for i, r in enumerate(alone) if int(r["updates"]) > 0)
    assert other[:first] == alone[:first]
    assert all(torch.isfinite(params(tmp_path / "b" / f"s{s}")).all() for s in SEEDS)


def test_cli_runs_resumes_and_reports_batched_seeds(tmp_path: Path) -> None:
    from typer.testing import CliRunner

    from bipedbench.cli import app

    def cli(*args: object) -> tuple[int, str]:
        result = CliRunner().invoke(app, [str(a) for a in args])
        return result.exit_code, result.output

    root = tmp_path / "seeds"
    quick = ["--env", "Pendulum-v1", "--agent", "td3", "--hidden-sizes", "16,16"]
    quick += ["--steps", "600", "--start-steps", "200", "--eval-every", "300"]
    quick += ["--eval-episodes", "1", "--no-progress", "--threads", "1"]
    code, out = cli("run", *quick, "--seeds", "0,3", "--out", root)
    assert code == 0, out
    assert "Done: seed 0" in out and "Done: seed 3" in out
    for seed in (0, 3):
        config = json.loads((root / f"s{seed}" / "config.json").read_text())
        assert config["run"]["train"]["seed"] == seed
    # every single-run command works on a seed's directory
    code, out = cli("eval", root / "s3", "--episodes", "1", "--json")
    assert code == 0, out
    code, out = cli("run", "--resume", root, "--no-progress", "--threads", "1")
    assert code == 0 and "Finished already: seeds 0, 3" in out, out
    code, out = cli("run", "--resume", root, "--steps", "800", "--no-progress", "--threads", "1")
    assert code == 0 and "Resuming" in out and "s0 at 600" in out, out
    assert json.loads((root / "s0" / "summary.json").read_text())["steps"] == 800
    code, out = cli("run", *quick, "--seeds", "0-1", "--seed", "2", "--out", tmp_path / "x")
    assert code != 0 and "--seed or --seeds" in out
    code, out = cli("run", *quick, "--seeds", "1,1", "--out", tmp_path / "y")
    assert code != 0 and "repeated" in out
    assert not (tmp_path / "x").exists() and not (tmp_path / "y").exists()
