"""True-Q error: the rollout against closed forms, the reservoir's uniformity, exact restores
on both simulators, and `run --q-error` end to end."""

from __future__ import annotations

import csv
import json

import gymnasium as gym
import numpy as np
import pytest

from bipedbench.analysis.q_error import (
    StateReservoir,
    StoredState,
    discounted_return,
    last_window_mean_abs,
    normalised_error,
    true_q,
    true_q_lockstep,
)
from bipedbench.training import EnvConfig, RunConfig, TrainConfig, Trainer
from bipedbench.training.q_error_probe import QErrorProbe
from tests.conftest import BACKEND_NAMES

GAMMA = 0.99


class Countdown:
    """Reward 1 per step; terminates when its counter reaches 0; state = the counter."""

    def __init__(self, counter: int) -> None:
        self.counter = counter

    def snapshot(self) -> int:
        return self.counter

    def restore(self, snapshot: int) -> None:
        self.counter = snapshot

    def step(self, action):
        self.counter -= 1
        return np.zeros(1, np.float32), 1.0, self.counter <= 0, False, {}


def test_true_q_matches_the_closed_form():
    env = Countdown(0)
    state = StoredState(snapshot=30, action=np.zeros(1), window=np.zeros((2, 1)))
    policy = lambda window: np.zeros(1)  # noqa: E731
    # Terminates after 30 steps: Σ_{k<30} γ^k = (1 − γ^30) / (1 − γ).
    assert true_q(env, state, policy, GAMMA, horizon=500) == pytest.approx(
        (1 - GAMMA**30) / (1 - GAMMA)
    )
    # Cut by the horizon first.
    assert true_q(env, state, policy, GAMMA, horizon=10) == pytest.approx(
        (1 - GAMMA**10) / (1 - GAMMA)
    )
    # The offset is paid on every step: (1 − 0.5) Σ γ^k.
    assert true_q(env, state, policy, GAMMA, 500, reward_offset=-0.5) == pytest.approx(
        0.5 * (1 - GAMMA**30) / (1 - GAMMA)
    )
    assert env.counter == 0, "the rollout ran from the restored state"
    assert discounted_return(np.array([1.0, 2.0, 4.0]), 0.5) == pytest.approx(3.0)
    assert normalised_error(12.0, 10.0) == pytest.approx(0.2)
    assert normalised_error(8.0, -10.0) == pytest.approx(1.8)
    assert last_window_mean_abs([10, 20, 30], [0.5, -0.1, 0.3], 30, 15) == pytest.approx(0.2)


def test_the_reservoir_is_a_uniform_sample():
    """Every one of 50 offered items ends in a 10-slot reservoir with probability 1/5."""
    counts = np.zeros(50)
    rng = np.random.default_rng(0)
    trials = 4000
    for _ in range(trials):
        reservoir = StateReservoir(10, rng)
        for i in range(50):
            slot = reservoir.offer()
            if slot is not None:
                reservoir.put(slot, StoredState(i, np.zeros(1), np.zeros((1, 1))))
        for s in reservoir.states():
            counts[s.snapshot] += 1
    expected = trials * 10 / 50
    # Binomial SD ≈ √(800 · 0.8) ≈ 25: all within 5 SD.
    assert np.abs(counts - expected).max() < 5 * np.sqrt(expected * 0.8), counts
    with pytest.raises(ValueError, match="capacity"):
        StateReservoir(0, rng)


@pytest.mark.parametrize("backend", BACKEND_NAMES)
def test_restored_states_replay_the_transition_exactly(backend):
    """A stored state, restored after the env has moved on, takes its action to the same
    observation and reward as the first time: the true Q starts from the real state."""
    env = gym.make(f"bipedbench/Walker2d-{backend}-v1").unwrapped
    env.reset(seed=0)
    rng = np.random.default_rng(1)
    for _ in range(12):  # into contact
        env.step(rng.uniform(-0.5, 0.5, 6))
    action = rng.uniform(-1, 1, 6)
    snap = env.snapshot()
    obs, reward, *_ = env.step(action)
    for _ in range(20):
        env.step(rng.uniform(-1, 1, 6))
    env.restore(snap)
    obs2, reward2, *_ = env.step(action)
    np.testing.assert_array_equal(obs, obs2)
    assert reward == reward2
    env.close()


@pytest.mark.parametrize("backend", BACKEND_NAMES)
def test_lockstep_rollouts_are_the_one_at_a_time_rollouts(backend):
    """Rollouts stepped side by side in 4 envs (11 states: the last batch is short), the
    policy called once per step for all: the same true Q as :func:`true_q`, to the bit, for
    a policy that treats each window on its own (an agent's batched forward pass is allowed
    float rounding on top, agents/contract.py). Some rollouts fall before the horizon."""
    env_id = f"bipedbench/Walker2d-{backend}-v1"
    owner = gym.make(env_id).unwrapped
    owner.reset(seed=0)
    rng = np.random.default_rng(2)
    obs_dim = owner.observation_space.shape[0]
    states = []
    for i in range(11):
        for _ in range(int(rng.integers(3, 9))):
            if owner.step(rng.uniform(-0.5, 0.5, 6))[2]:
                owner.reset(seed=i)
        window = rng.normal(size=(2, obs_dim))
        states.append(StoredState(owner.snapshot(), rng.uniform(-1, 1, 6), window))

    def policy_batch(windows):
        return np.tanh(0.3 * windows[:, -1, 8:14] - windows[:, 0, :6])

    def policy(window):
        return policy_batch(window[None])[0]

    horizon, offset = 60, -0.5
    one_by_one = [true_q(owner, s, policy, GAMMA, horizon, offset) for s in states]
    others = [gym.make(env_id).unwrapped for _ in range(3)]
    for other in others:
        other.reset(seed=5)
    lockstep = true_q_lockstep(
        [owner, *others], owner, states, policy_batch, GAMMA, horizon, offset
    )
    assert lockstep == one_by_one
    # By hand, for two of the states: the rollout reads the window it keeps up to date.
    for j, s in enumerate(states[:2]):
        owner.restore(s.snapshot)
        window, action, rewards = s.window.copy(), s.action, []
        for _ in range(horizon):
            obs, reward, terminated, *_ = owner.step(action)
            rewards.append(reward + offset)
            if terminated:
                break
            window = np.concatenate([window[1:], obs[None]])
            action = policy(window)
        assert one_by_one[j] == pytest.approx(
            sum(r * GAMMA**k for k, r in enumerate(rewards)), rel=1e-12
        )
    full = (1 - GAMMA**horizon) / (1 - GAMMA)
    assert min(one_by_one) < 0.5 * full, "a rollout that falls early"
    for env in [owner, *others]:
        env.close()


def _config(**train) -> RunConfig:
    settings = dict(steps=1000, start_steps=500, eval_every=1000, eval_episodes=1, seed=0)
    settings |= dict(q_error=True, q_error_every=500, q_error_states=20, q_error_horizon=50)
    settings |= train
    return RunConfig(
        "td3",
        {"hidden_sizes": [16, 16]},
        TrainConfig(**settings),
        EnvConfig("mujoco", "walker2d", None),
        "paper_rd",
    )


def test_run_with_q_error_writes_q_error_csv_and_the_summary(tmp_path):
    trainer = Trainer(_config(), threads=1)
    trainer.start(tmp_path / "run")
    evaluations = trainer.run(progress=False)
    with (tmp_path / "run" / "q_error.csv").open() as f:
        rows = list(csv.DictReader(f))
    # every 50 steps once the buffer holds a batch (100 transitions)
    assert [int(r["step"]) for r in rows] == list(range(100, 1001, 50))
    measured = [r for r in rows if r["true_q"]]
    assert [int(r["step"]) for r in measured] == [500, 1000]
    assert all(int(r["states"]) == 20 for r in measured)
    for r in measured:
        err = normalised_error(float(r["estimated_q_states"]), float(r["true_q"]))
        assert float(r["normalised_error"]) == pytest.approx(err)
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    expected = np.mean([abs(float(r["normalised_error"])) for r in measured])
    assert summary["q_error_last_50k"] == pytest.approx(expected)
    from bipedbench.experiments.report import write_report

    report = write_report([tmp_path / "run"], tmp_path / "report").read_text()
    assert "## Q-value error" in report and "| TD3 + r^d | 0 | 2 | 20 |" in report
    assert " (one seed) |" in report and "nan" not in report, "one seed has no SD"
    assert "| 1592.06 ± 578.32 (PyBullet) at 300,000 steps |" in report, (
        "a MuJoCo run: the paper's figure is PyBullet's"
    )
    assert f"{100 * expected:.2f} % | 19.86 % (PyBullet) |" in report, "the paper's, elsewhere"
    assert (tmp_path / "report" / "q_values.png").is_file()
    # Measuring changes nothing about the run itself.
    plain = Trainer(_config(q_error=False), threads=1)
    plain.start(tmp_path / "plain")
    assert plain.run(progress=False)[0]["mean_return"] == evaluations[0]["mean_return"]


def test_q_error_refuses_what_it_cannot_measure():
    with pytest.raises(ValueError, match="gait terms, which a restored state cannot replay"):
        Trainer(RunConfig(**{**vars(_config()), "reward": "paper"}), threads=1)
    pendulum = RunConfig(**{**vars(_config()), "env": EnvConfig(None, None, "Pendulum-v1")})
    with pytest.raises(ValueError, match="cannot restore states"):
        Trainer(pendulum, threads=1)


@pytest.mark.filterwarnings("ignore:step\\(\\) after the episode terminated")
@pytest.mark.parametrize("robot", ["walker2d", "atlas"])
@pytest.mark.parametrize("backend", BACKEND_NAMES)
def test_a_snapshot_as_arrays_restores_in_a_new_env(backend, robot):
    """`snapshot_to_arrays` (what a checkpoint keeps of a stored state) turned back into a
    snapshot by another env of the same id gives the same next steps: bit-identical for
    Walker2d; Atlas on PyBullet within 1e-12 (its .bullet file rounds the last bit of a few
    values)."""
    import bipedbench

    env_id = bipedbench.env_id(robot, backend)
    first = gym.make(env_id).unwrapped
    first.reset(seed=0)
    rng = np.random.default_rng(1)
    n = first.action_space.shape[0]
    for _ in range(15):  # into contact
        first.step(rng.uniform(-0.5, 0.5, n))
    arrays = first.snapshot_to_arrays(first.snapshot())
    assert all(a.dtype != object for a in arrays.values())
    actions = rng.uniform(-0.5, 0.5, (40, n))
    expected = np.array([first.step(a)[0] for a in actions])
    other = gym.make(env_id).unwrapped
    other.reset(seed=7)
    other.restore(other.snapshot_from_arrays(arrays))
    got = np.array([other.step(a)[0] for a in actions])
    if robot == "walker2d":
        np.testing.assert_array_equal(got, expected)
    else:
        np.testing.assert_allclose(got, expected, rtol=0, atol=1e-12)
    broken = {**arrays, "backend": arrays["backend"][: len(arrays["backend"]) // 2]}
    with pytest.raises(ValueError, match="not a snapshot of this env"):
        other.restore(other.snapshot_from_arrays(broken))
    first.close()
    other.close()


@pytest.mark.parametrize("backend", BACKEND_NAMES)
def test_a_resumed_q_error_run_measures_what_the_uninterrupted_run_does(
    backend, tmp_path, monkeypatch
):
    """The checkpoint keeps the reservoir's states and the measurement's generators: a run
    crashed after its checkpoint and resumed writes the same q_error.csv (seconds aside)."""
    config = _config(steps=1000, checkpoint_every=500, q_error_every=250)
    config.env = EnvConfig(backend, "walker2d", None)
    reference = Trainer(config, threads=1)
    reference.start(tmp_path / "ref")
    reference.run(progress=False)

    class Crash(Exception):
        pass

    crashing = Trainer(config, threads=1)
    crashing.start(tmp_path / "run")
    measure = QErrorProbe.measure

    def measure_then_crash(self, step, buffer, batch_size, agent, true):
        measure(self, step, buffer, batch_size, agent, true)
        if step >= 750 and true:
            raise Crash

    monkeypatch.setattr(QErrorProbe, "measure", measure_then_crash)
    with pytest.raises(Crash):
        crashing.run(progress=False)
    monkeypatch.undo()
    resumed = Trainer(config, threads=1)
    resumed.resume(tmp_path / "run")
    assert 0 < resumed.state.step < 750 and len(resumed.q_probe.reservoir.states()) == 20
    resumed.run(progress=False)

    def table(run):
        with (tmp_path / run / "q_error.csv").open() as f:
            return [{k: v for k, v in r.items() if k != "seconds"} for r in csv.DictReader(f)]

    assert table("run") == table("ref")
    assert sum(1 for r in table("ref") if r["true_q"]) == 4


def test_every_paper_method_has_a_report_label():
    """The Q-value-error runs of ATD3 and ATD3_RNN (on r^d) are paper methods too."""
    from bipedbench.experiments.paper import ALL_METHODS
    from bipedbench.experiments.report import method_label

    assert method_label("atd3", "paper_rd") == "ATD3 + r^d"
    assert method_label("atd3_rnn", "paper_rd") == "ATD3_RNN + r^d"
    assert {method_label(m.agent, m.reward) for m in ALL_METHODS.values()} == {
        m.label for m in ALL_METHODS.values()
    }
    assert method_label("mine", "paper") == "mine + paper"


def test_q_error_envs_is_an_execution_setting_that_resume_accepts(tmp_path):
    """`--q-error-envs` on a fresh run and, like --threads, changed on --resume: the run
    goes on with the new value and its q_error.csv continues."""
    from typer.testing import CliRunner

    from bipedbench.cli import app

    out = tmp_path / "run"
    args = ["run", "--backend", "mujoco", "--agent", "atd3_rnn", "--reward", "paper_rd"]
    args += ["--actor-gru", "8", "--actor-hidden", "8", "--critic-gru", "8"]
    args += ["--critic-action", "4", "--critic-hidden", "8", "--steps", "500"]
    args += ["--start-steps", "300", "--eval-every", "250", "--eval-episodes", "1"]
    args += ["--q-error", "--q-error-every", "250", "--q-error-states", "6"]
    args += ["--q-error-horizon", "20", "--q-error-envs", "1", "--threads", "1"]
    args += ["--no-progress", "--out", str(out)]
    runner = CliRunner()
    result = runner.invoke(app, args)
    assert result.exit_code == 0, result.output
    config = json.loads((out / "config.json").read_text())
    assert config["run"]["train"]["q_error_envs"] == 1
    resume = ["run", "--resume", str(out), "--steps", "750", "--q-error-envs", "4"]
    result = runner.invoke(app, [*resume, "--threads", "1", "--no-progress"])
    assert result.exit_code == 0, result.output
    config = json.loads((out / "config.json").read_text())
    assert config["run"]["train"]["q_error_envs"] == 4
    with (out / "q_error.csv").open() as f:
        measured = [int(r["step"]) for r in csv.DictReader(f) if r["true_q"]]
    assert measured == [250, 500, 750]
    result = runner.invoke(app, ["run", "--resume", str(out), "--q-error-envs", "0"])
    assert result.exit_code != 0 and "q_error_envs must be a positive" in result.output
