"""`bipedbench robustness`: the grid, the score, the unperturbed cell = `bipedbench eval`."""

from __future__ import annotations

import csv
import json

import pytest
from typer.testing import CliRunner

from bipedbench.cli import app
from bipedbench.experiments.robustness import (
    STANDARD,
    SUITES,
    grid_name,
    load_suite,
    perturbation,
    suite_name,
)

runner = CliRunner()


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    out = tmp_path_factory.mktemp("rob") / "run"
    args = ["run", "--backend", "mujoco", "--agent", "td3", "--hidden-sizes", "8,8", "--steps"]
    args += ["300", "--start-steps", "150", "--eval-every", "300", "--eval-episodes", "2"]
    assert (
        runner.invoke(app, [*args, "--no-progress", "--threads", "1", "--out", str(out)]).exit_code
        == 0
    )
    return out


def test_a_custom_suite_on_both_backends(trained, tmp_path):
    suite = tmp_path / "suite.toml"
    suite.write_text("[perturbations]\nmass_scale = [1.2]\npush = [30.0]\n")
    result = runner.invoke(app, ["robustness", str(trained), "--suite", str(suite),
                                 "--episodes", "2", "--out", str(tmp_path / "r")])  # fmt: skip
    assert result.exit_code == 0, result.output
    with (tmp_path / "r" / "robustness.csv").open() as f:
        rows = list(csv.DictReader(f))
    assert [(r["backend"], r["perturbation"]) for r in rows] == [
        ("mujoco", "none"), ("mujoco", "mass_scale"), ("mujoco", "push"),
        ("pybullet", "none"), ("pybullet", "mass_scale"), ("pybullet", "push"),
    ]  # fmt: skip
    # The unperturbed cell on the training backend is `bipedbench eval`, exactly.
    evaluation = runner.invoke(app, ["eval", str(trained), "--episodes", "2", "--json"])
    expected = json.loads(evaluation.output.strip().splitlines()[-1])["mean_return"]
    assert float(rows[0]["mean_return"]) == expected
    assert float(rows[0]["retained"]) == 1.0
    data = json.loads((tmp_path / "r" / "robustness.json").read_text())
    retained = [min(max(float(r["retained_train"]), 0), 1) for r in rows[1:]]
    assert data["score"] == pytest.approx(sum(retained) / len(retained))
    assert (tmp_path / "r" / "robustness.png").stat().st_size > 10_000


def test_named_suites_are_versioned_and_frozen():
    """A suite's name never changes its grid (like an env id): `standard` is the latest
    version, outputs record the versioned name, and a grid is recognised by its levels."""
    assert load_suite("standard") == STANDARD == SUITES["standard-v2"]
    assert suite_name("standard") == "standard-v2" and suite_name("x.toml") == "x.toml"
    v1, v2 = SUITES["standard-v1"], SUITES["standard-v2"]
    assert v1["push"] == [-60.0, -30.0, 30.0, 60.0] and v2["push"] == [-10.0, -5.0, 5.0, 10.0]
    assert {k: v for k, v in v1.items() if k != "push"} == {
        k: v for k, v in v2.items() if k != "push"
    }
    assert v1 == {
        "mass_scale": [0.8, 0.9, 1.1, 1.2],
        "torso_mass_scale": [0.5, 1.5, 2.0],
        "friction_scale": [0.25, 0.5, 1.5],
        "motor_scale": [0.6, 0.8, 1.2],
        "slope_deg": [-5.0, -2.5, 2.5, 5.0],
        "push": [-60.0, -30.0, 30.0, 60.0],
        "obs_noise": [0.01, 0.05, 0.1],
        "action_noise": [0.05, 0.1, 0.2],
        "action_latency": [1, 2, 3],
    }
    assert sum(map(len, v2.values())) == 30, "30 perturbed cells + none, per simulator"
    assert grid_name(load_suite("standard-v1")) == "standard-v1"
    assert grid_name({**v2, "push": [5, 10]}) == "custom"
    with pytest.raises(ValueError, match="unknown suite 'standard-v9'"):
        load_suite("standard-v9")


@pytest.mark.parametrize("backend", ["mujoco", "pybullet"])
def test_standard_v2_pushes_deliver_their_impulse(backend):
    """Every push of standard-v2 gives the robot its impulse along x within 2 % one control
    step later, at the env's own time step (zero gravity, from rest); standard-v1's 30 N s
    does not (the integrator error of benchmarks/experiments/push_momentum.py), which is why
    v2 exists."""
    from bipedbench.experiments.robustness import mujoco_push_momentum as mujoco_momentum
    from bipedbench.experiments.robustness import pybullet_push_momentum as pybullet_momentum

    momentum = (lambda j: mujoco_momentum(j, 1)) if backend == "mujoco" else pybullet_momentum
    for level in {abs(x) for x in SUITES["standard-v2"]["push"]}:
        assert momentum(level)[0] == pytest.approx(level, rel=0.02)
    assert abs(momentum(30.0)[0] - 30.0) > 0.1 * 30.0


def test_suites_and_cells_are_checked(tmp_path):
    assert perturbation("push", -30).push_impulse == -30.0
    assert perturbation("action_latency", 2).action_latency == 2
    bad = tmp_path / "bad.toml"
    bad.write_text("[perturbations]\nwind = [1.0]\n")
    with pytest.raises(ValueError, match="unknown perturbation 'wind'"):
        load_suite(bad)
    bad.write_text("[perturbations]\nmass_scale = [-1.0]\n")
    with pytest.raises(ValueError, match=r"mass_scale must be in \(0, 100.0\]"):
        load_suite(bad)


def test_push_recovery_bisects_between_a_pass_and_a_fail(trained):
    from bipedbench.experiments.robustness import push_recovery

    r = push_recovery(trained, "mujoco", "backward", episodes=2, need=2, high=50.0, iterations=2)
    # An untrained policy falls long before the push at step 200: nothing passes.
    assert r.probes[0] == (50.0, 0)
    assert [p[0] for p in r.probes] == [50.0, 25.0, 12.5]
    assert r.survived == 0.0 and r.failed == 12.5
    with pytest.raises(ValueError, match="forward or backward"):
        push_recovery(trained, "mujoco", "up")


def test_a_killed_suite_resumes_where_it_stopped(trained, tmp_path):
    """Cells are appended to robustness/cells.partial.jsonl as they finish; run again with
    the same arguments, the suite reuses them and gives what an uninterrupted run gives. A
    partial file of other arguments is not reused, and none is left at the end."""
    from bipedbench.experiments.robustness import PARTIAL, run_suite

    suite = tmp_path / "suite.toml"
    suite.write_text("[perturbations]\nmass_scale = [1.2]\npush = [30.0]\n")
    args = ["robustness", str(trained), "--suite", str(suite), "--no-progress"]
    whole = runner.invoke(app, [*args, "--episodes", "2", "--out", str(tmp_path / "whole")])
    assert whole.exit_code == 0, whole.output
    assert not (tmp_path / "whole" / PARTIAL).exists()

    def killed(cell):
        if cell.backend == "pybullet":
            raise KeyboardInterrupt

    grid = load_suite(suite)
    with pytest.raises(KeyboardInterrupt):
        run_suite(trained, grid, ["mujoco", "pybullet"], 2, 0,
                  partial=tmp_path / "r" / PARTIAL, on_cell=killed)  # fmt: skip
    assert len((tmp_path / "r" / PARTIAL).read_text().splitlines()) == 1 + 4  # key + cells
    resumed = runner.invoke(app, [*args, "--episodes", "2", "--out", str(tmp_path / "r")])
    assert resumed.exit_code == 0, resumed.output
    assert "resuming: 4 of 6 cells already measured" in resumed.output
    csv_of = lambda d: (tmp_path / d / "robustness.csv").read_text()  # noqa: E731
    assert csv_of("r") == csv_of("whole")
    assert not (tmp_path / "r" / PARTIAL).exists()

    with pytest.raises(KeyboardInterrupt):
        run_suite(trained, grid, ["mujoco", "pybullet"], 2, 0,
                  partial=tmp_path / "other" / PARTIAL, on_cell=killed)  # fmt: skip
    other = runner.invoke(app, [*args, "--episodes", "1", "--out", str(tmp_path / "other")])
    assert other.exit_code == 0 and "resuming" not in other.output


def test_report_shows_each_runs_robustness(trained, tmp_path):
    """`bipedbench report` adds a row per run with a robustness result: suite, score, the
    unperturbed return on each simulator and the retained return per perturbation."""
    import shutil

    from bipedbench.experiments.report import write_report

    run = tmp_path / "run"
    shutil.copytree(trained, run)
    args = ["robustness", str(run), "--suite", "standard-v1", "--backends", "mujoco"]
    result = runner.invoke(app, [*args, "--episodes", "1", "--no-progress"])
    assert result.exit_code == 0, result.output
    with (run / "robustness" / "robustness.csv").open() as f:
        rows = list(csv.DictReader(f))
    score = json.loads((run / "robustness" / "robustness.json").read_text())["score"]
    text = write_report([run], tmp_path / "report").read_text()
    push = [float(r["retained"]) for r in rows if r["perturbation"] == "push"]
    line = next(x for x in text.splitlines() if "| 0 | mujoco | standard-v1 |" in x)
    cols = [c.strip() for c in line.strip("|").split("|")]
    assert cols[4] == f"{score:.3f}"
    assert cols[5] == f"{float(rows[0]['mean_return']):.0f}"
    assert cols[5 + list(STANDARD).index("push") + 1] == f"{sum(push) / len(push):.2f}"
