"""Gait similarity to humans: hand-computed checks of every measure, the reference data,
and `bipedbench analyze` end to end."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from typer.testing import CliRunner

from bipedbench.analysis.gait_similarity import (
    JOINTS,
    cosine_similarity,
    dtw_distance,
    frechet_distance,
    gait_cycles,
    gait_similarity,
    load_human_gait,
    reference_path,
    resample,
)
from bipedbench.cli import app

DT = 0.0165
PERIOD = 40  # steps per synthetic gait


def test_cosine_of_a_curve_with_itself_and_its_negative():
    curve = np.sin(np.linspace(0, 2 * np.pi, 50)) + 0.3
    assert cosine_similarity(curve, curve) == pytest.approx(1.0)
    assert cosine_similarity(curve, -curve) == pytest.approx(-1.0)
    assert cosine_similarity(curve, 3.0 * curve) == pytest.approx(1.0), "scale-free"
    assert cosine_similarity(np.zeros(5), curve[:5]) == 0.0
    assert cosine_similarity([1.0, 0.0], [0.0, 1.0]) == pytest.approx(0.0)


def test_resampling_keeps_ends_and_straight_lines():
    out = resample(np.array([0.0, 1.0, 4.0]), 5)  # phase 0, .25, .5, .75, 1 over 3 samples
    np.testing.assert_allclose(out, [0.0, 0.5, 1.0, 2.5, 4.0])
    line = np.linspace(2.0, 7.0, 37)[:, None] * np.ones((1, 3))
    np.testing.assert_allclose(resample(line, 100)[:, 0], np.linspace(2.0, 7.0, 100))


def test_dtw_and_frechet_by_hand():
    # The same shape at another pace aligns perfectly.
    assert dtw_distance([0, 1, 2], [0, 1, 1, 2]) == 0.0
    assert frechet_distance([0, 1, 2], [0, 1, 1, 2]) == 0.0
    # Two samples each, 1 apart everywhere: DTW sum 2 over 4 samples; Fréchet 1.
    assert dtw_distance([0, 0], [1, 1]) == pytest.approx(0.5)
    assert frechet_distance([0, 0], [1, 1]) == pytest.approx(1.0)
    # A peak that the other curve lacks: Fréchet is the peak height; DTW pays it once.
    assert frechet_distance([0, 2, 0], [0, 0, 0]) == pytest.approx(2.0)
    assert dtw_distance([0, 2, 0], [0, 0, 0]) == pytest.approx(2.0 / 6)


# sha256 of the project's shared reference data (shared/data/human_gait_schwartz2008.csv)
# when it was copied into the package: the test needs nothing outside the repository.
REFERENCE_SHA256 = "4b49c2d93a632e7a511ec1abb0e642f5bc2898c2e7395fb48a54277e28b1cc97"


def test_the_packaged_reference_is_the_shared_data_with_its_attribution():
    import hashlib

    assert hashlib.sha256(reference_path().read_bytes()).hexdigest() == REFERENCE_SHA256
    readme = (reference_path().parent / "README.md").read_text()
    assert "Schwartz" in readme and "CC-BY-SA" in readme
    human = load_human_gait()
    assert human.speed == "Free" and human.mean.shape == (51, 3) and human.phase[-1] == 1.0
    assert human.mean[:, 1].max() > 50, "knee flexion peaks at ≈ 60° in swing"


def test_bad_references_are_clear_errors(tmp_path):
    with pytest.raises(ValueError, match="cannot read"):
        load_human_gait(tmp_path / "none.csv")
    with pytest.raises(ValueError, match="no rows for speed 'Jog'"):
        load_human_gait(speed="Jog")
    bad = tmp_path / "bad.csv"
    bad.write_text("speed,gait_cycle_pct\nFree,0\n")
    with pytest.raises(ValueError, match="missing column"):
        load_human_gait(bad)


def _episode(curves_deg: np.ndarray, gaits: int, speed: float, offset: float = 10.0):
    """A synthetic episode: ``gaits`` identical gaits whose right and left joint angles
    follow ``curves_deg`` (PERIOD + 1, 3) (+ a constant offset), the right heel striking
    every PERIOD steps (the left half a period later), moving at ``speed`` m/s."""
    n = gaits * PERIOD + 1
    one = resample(curves_deg, PERIOD + 1)[:-1]
    q = np.radians(np.vstack([np.tile(one, (gaits, 1)), one[:1]]) + offset)
    joint_pos = np.hstack([q, np.roll(q, PERIOD // 2, axis=0)])
    phase = np.arange(n) % PERIOD
    right = phase < PERIOD // 2
    left = ((np.arange(n) + PERIOD // 2) % PERIOD) < PERIOD // 2
    x = speed * DT * np.arange(n)
    return joint_pos, np.stack([right, left], axis=1), x


def test_a_robot_that_walks_like_the_reference_scores_one():
    human = load_human_gait()
    q, c, x = _episode(human.mean, gaits=6, speed=1.2)
    # Strikes at 40, 80, …, 200: the contact at step 0 is the initial state, not a strike.
    assert gait_cycles(c[:, 0]) == [(40, 80), (80, 120), (120, 160), (160, 200)]
    result = gait_similarity([q], [c], [x], DT, human)
    for name in JOINTS:
        j = result.joints[name]
        assert j.cosine == pytest.approx(1.0, abs=2e-3), name
        assert j.dtw_deg < 0.5 and j.frechet_deg < 2.0 and j.in_band > 0.95, (name, j)
    assert result.score == pytest.approx(1.0, abs=2e-3)
    assert result.speed == pytest.approx(1.2)
    assert result.cadence == pytest.approx(60 * 2 / (PERIOD * DT))
    assert result.step_length == pytest.approx(1.2 * PERIOD * DT / 2)
    # Mirror image of every joint: the cosine turns to −1 (after the offset is removed).
    mirrored = gait_similarity([2 * np.radians(10.0) - q], [c], [x], DT, human)
    assert mirrored.score == pytest.approx(-1.0, abs=2e-3)
    assert mirrored.joints["knee"].dtw_deg > 10


def test_no_gait_gives_nan_not_a_number_that_looks_real():
    q = np.zeros((300, 6))
    c = np.ones((300, 2), bool)  # standing on both feet
    result = gait_similarity([q], [c], [np.zeros(300)], DT)
    assert result.gaits == (0, 0) and math.isnan(result.score) and math.isnan(result.speed)


def test_cli_analyze_writes_the_report(tmp_path):
    runner = CliRunner()
    run = tmp_path / "run"
    args = ["run", "--backend", "mujoco", "--agent", "td3", "--hidden-sizes", "8,8"]
    args += ["--steps", "200", "--start-steps", "200", "--eval-every", "200"]
    args += ["--eval-episodes", "1", "--no-progress", "--threads", "1", "--out", str(run)]
    assert runner.invoke(app, args).exit_code == 0
    result = runner.invoke(app, ["analyze", str(run), "--episodes", "2"])
    assert result.exit_code == 0, result.output
    data = json.loads((run / "analysis" / "gait_similarity.json").read_text())
    assert data["episodes"] == 2 and data["env"] == "bipedbench/Walker2d-mujoco-v2"
    assert set(data["joints"]) == set(JOINTS) and "cadence_steps_per_min" in data
    assert (run / "analysis" / "gait_curves.png").stat().st_size > 10_000
    assert data["policy_step"] == 200 and data["reference"] == "packaged"
    # A report reuses an analysis of the same policy and episodes, and redoes another.
    report = ["report", str(run), "--similarity", "--out", str(tmp_path / "rep")]
    mtime = (run / "analysis" / "gait_similarity.json").stat().st_mtime_ns
    assert runner.invoke(app, [*report, "--episodes", "2"]).exit_code == 0
    assert (run / "analysis" / "gait_similarity.json").stat().st_mtime_ns == mtime
    assert runner.invoke(app, [*report, "--episodes", "1"]).exit_code == 0
    assert json.loads((run / "analysis" / "gait_similarity.json").read_text())["episodes"] == 1
    pendulum = tmp_path / "pendulum"
    args = ["run", "--env", "Pendulum-v1", "--agent", "td3", "--hidden-sizes", "8,8"]
    args += ["--steps", "200", "--start-steps", "200", "--eval-every", "200"]
    args += ["--eval-episodes", "1", "--no-progress", "--threads", "1", "--out", str(pendulum)]
    assert runner.invoke(app, args).exit_code == 0
    result = runner.invoke(app, ["analyze", str(pendulum)])
    assert result.exit_code == 1 and "not a bipedbench robot env" in result.output
