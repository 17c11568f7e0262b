"""The paper's setup as the suite runs it: the default training reward, the named baseline
and authors' specs, the `walks` verdict, and `--reward paper` on a real bipedbench env."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from bipedbench.analysis.walking import WalkCriteria, walk_verdict
from bipedbench.cli import app
from bipedbench.rewards.gait import GaitRewardShaper
from bipedbench.rewards.spec import make_shaper, parse_reward_spec
from bipedbench.training import EnvConfig, RunConfig, TrainConfig, Trainer


def rows(path: Path) -> list[dict[str, str]]:
    with path.open() as f:
        return list(csv.DictReader(f))


# --- the walks verdict ----------------------------------------------------------------


def _alternating(strikes: int, period: int = 40, down: int = 20) -> np.ndarray:
    """Right-foot contacts with ``strikes`` heel strikes (up first, then down ``down`` steps)."""
    cycle = np.r_[np.zeros(period - down, bool), np.ones(down, bool)]
    return np.tile(cycle, strikes)


def test_walk_verdict_needs_both_distance_and_steps():
    ten = _alternating(10)
    assert walk_verdict(0.0, 6.0, ten).walks
    verdict = walk_verdict(0.0, 6.0, _alternating(9))
    assert not verdict.walks and verdict.right_heel_strikes == 9
    assert not walk_verdict(0.0, 4.9, ten).walks, "too short a distance"
    assert not walk_verdict(1.0, 5.5, ten).walks, "displacement, not the end position"
    # Standing on both feet from the start is no heel strike at all.
    standing = walk_verdict(0.0, 0.0, np.ones(1000, bool))
    assert standing.right_heel_strikes == 0 and not standing.walks
    # Contact chatter shorter than the debounce does not count as strikes.
    chatter = np.tile([False, True], 200)
    assert walk_verdict(0.0, 10.0, chatter).right_heel_strikes == 0
    loose = WalkCriteria(min_displacement=1.0, min_right_heel_strikes=2)
    assert walk_verdict(0.0, 1.5, _alternating(2), loose).walks


# --- reward specs -----------------------------------------------------------------------


def test_paper_baseline_and_authors_specs():
    assert str(parse_reward_spec("paper_rd")) == "rd+offset"
    assert parse_reward_spec("paper_rd").offset == -0.5 and not parse_reward_spec("paper_rd").terms
    authors = parse_reward_spec("paper_authors")
    assert authors.rs_whole_run and authors.terms == parse_reward_spec("paper").terms
    shaper = make_shaper(authors)
    assert isinstance(shaper, GaitRewardShaper)
    assert shaper.params.double_support_whole_run
    assert not make_shaper("paper").params.double_support_whole_run
    with pytest.raises(ValueError, match="two forms of r"):
        parse_reward_spec("rd+rs+rs_whole")


def test_the_authors_rs_penalises_every_step_of_the_run():
    """Both feet down from the start: the paper pays −2 once at step 100, the authors'
    code −2 on each of the 101 steps; both end the episode there."""
    totals = {}
    for spec in ("rd+rs", "rd+rs_whole"):
        shaper = make_shaper(spec)
        shaper.reset()
        info = {"foot_contacts": np.array([True, True]), "joint_angles": np.zeros(6)}
        total, steps = 0.0, 0
        while steps < 200:
            step = shaper.step(0.0, info)
            steps += 1
            total += step.reward + float(np.sum(step.corrections[1]))
            if step.terminate:
                break
        total += float(np.sum(shaper.end_episode()[1]))
        assert steps == 101
        totals[spec] = total - 101 * -0.5  # without the offset
    assert totals["rd+rs"] == pytest.approx(-2.0)
    assert totals["rd+rs_whole"] == pytest.approx(-2.0 * 101)


def test_robot_runs_train_on_the_paper_reward_by_default_and_other_envs_on_rd(tmp_path):
    small = {"hidden_sizes": [8, 8]}
    train = TrainConfig(steps=50, start_steps=50, eval_every=50, eval_episodes=1)
    robot = Trainer(RunConfig("td3", small, train, EnvConfig("mujoco", "walker2d", None)), 1)
    assert robot.config.reward == "paper"
    other = Trainer(RunConfig("td3", small, train, EnvConfig(None, None, "Pendulum-v1")), 1)
    assert other.config.reward == "default"
    with pytest.raises(ValueError, match=r"gait terms, which need info\['foot_contacts'\]"):
        Trainer(RunConfig("td3", small, train, EnvConfig(None, None, "Pendulum-v1"), "paper"), 1)


# --- --reward paper on a real env -----------------------------------------------------------


def _feedback(obs: np.ndarray) -> np.ndarray:
    """The current normalised angles as the targets: a PD damper, standing on both feet."""
    return np.asarray(obs[8:20:2], dtype=np.float64)


def test_paper_reward_training_on_atlas_uses_real_contacts_and_ends_on_double_support(tmp_path):
    """The hold action keeps the boom Atlas standing on both feet: the gait shaper, fed the
    env's real contacts and angles, ends each training episode by r^s after 101 steps of
    double support, while evaluation episodes (no shaping) go on and score Σ r^d."""
    config = RunConfig(
        agent="td3",
        agent_config={"hidden_sizes": [8, 8]},
        train=TrainConfig(
            steps=250, start_steps=0, expl_noise=0.0, eval_every=250, eval_episodes=1, seed=0
        ),
        # v1: its observation normalises the angles over the ranges the action maps onto,
        # so feeding them back holds the pose (v2 normalises them as the authors did)
        env=EnvConfig("mujoco", "atlas", None, "v1"),
        reward="paper",
    )
    trainer = Trainer(config, threads=1)
    trainer.agent.act = lambda window: _feedback(window[-1])  # stand still, no learning
    trainer.agent.update = lambda batch: {}
    trainer.start(tmp_path / "run")
    trainer.run(progress=False)
    episodes = rows(tmp_path / "run" / "train.csv")
    first = episodes[0]
    # r^s fired (−2.0) and ended the episode; the offset was paid on every step.
    assert float(first["term_rs"]) == pytest.approx(-2.0)
    assert float(first["term_offset"]) == pytest.approx(-0.5 * int(first["length"]))
    assert int(first["length"]) < 150, "ended by double support, not by a fall"
    assert float(first["return"]) == pytest.approx(
        float(first["env_return"]) - 0.5 * int(first["length"]) - 2.0, abs=1e-6
    )
    # Evaluation is on the environment's reward only, with the same deterministic policy.
    evaluation = rows(tmp_path / "run" / "evaluations.csv")[-1]
    env = trainer.eval_env
    from bipedbench.training.environment import episode_seed
    from bipedbench.training.evaluation import EVAL_STREAM

    obs, _ = env.reset(seed=episode_seed(0, EVAL_STREAM, 0))
    total, done, steps = 0.0, False, 0
    while not done:
        obs, reward, term, trunc, _ = env.step(_feedback(obs))
        total, steps, done = total + reward, steps + 1, term or trunc
    assert steps > 150, "evaluation is not cut by r^s"
    assert float(evaluation["mean_return"]) == pytest.approx(total, abs=1e-9)
    assert float(evaluation["walks"]) == 0.0, "standing is not walking"
    assert abs(float(evaluation["mean_displacement"])) < 1.0


def test_cli_run_reports_walking_next_to_the_return(tmp_path):
    out = tmp_path / "run"
    args = ["run", "--backend", "pybullet", "--agent", "td3", "--hidden-sizes", "8,8"]
    args += ["--steps", "300", "--start-steps", "300", "--eval-every", "300"]
    args += ["--eval-episodes", "2", "--no-progress", "--threads", "1", "--out", str(out)]
    result = CliRunner().invoke(app, args)
    assert result.exit_code == 0, result.output
    assert "0% of its episodes walk" in result.output
    # Not a terminal: the run dir first, then one line per evaluation instead of a bar.
    assert result.output.index(f"Run directory: {out}") < result.output.index("step 300/300: ")
    assert "0/2 walk, 2/2 fall; best" in result.output
    config = json.loads((out / "config.json").read_text())
    assert config["run"]["reward"] == "paper"
    (evaluation,) = rows(out / "evaluations.csv")
    assert float(evaluation["walks"]) == 0.0 and evaluation["mean_right_heel_strikes"] != ""
    summary = json.loads((out / "summary.json").read_text())
    assert summary["best_walks"] == 0.0
    result = CliRunner().invoke(app, ["eval", str(out), "--episodes", "2"])
    assert result.exit_code == 0 and "0/2 walk" in result.output, result.output
