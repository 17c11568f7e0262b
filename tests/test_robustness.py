"""`bipedbench robustness`: the grid, the score, the unperturbed cell = `bipedbench eval`."""

from __future__ import annotations

import csv
import json

import pytest
from typer.testing import CliRunner

from bipedbench.cli import app
from bipedbench.robustness import STANDARD, load_suite, perturbation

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


def test_suites_and_cells_are_checked(tmp_path):
    assert load_suite("standard") == STANDARD
    assert perturbation("push", -30).push_impulse == -30.0
    assert perturbation("action_latency", 2).action_latency == 2
    bad = tmp_path / "bad.toml"
    bad.write_text("[perturbations]\nwind = [1.0]\n")
    with pytest.raises(ValueError, match="unknown perturbation 'wind'"):
        load_suite(bad)
    bad.write_text("[perturbations]\nmass_scale = [-1.0]\n")
    with pytest.raises(ValueError, match="mass_scale must be > 0"):
        load_suite(bad)


def test_push_recovery_bisects_between_a_pass_and_a_fail(trained):
    from bipedbench.robustness import push_recovery

    r = push_recovery(trained, "mujoco", "backward", episodes=2, need=2, high=50.0, iterations=2)
    # An untrained policy falls long before the push at step 200: nothing passes.
    assert r.probes[0] == (50.0, 0)
    assert [p[0] for p in r.probes] == [50.0, 25.0, 12.5]
    assert r.survived == 0.0 and r.failed == 12.5
    with pytest.raises(ValueError, match="forward or backward"):
        push_recovery(trained, "mujoco", "up")
