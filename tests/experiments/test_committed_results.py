"""Published results re-run from a fresh clone, by the command RESULTS documents: each
committed run keeps its best policy's actor (``best_policy.safetensors``, the leaderboard
archive's verified bytes), and ``bipedbench eval`` scores it as recorded."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from bipedbench.cli import app
from bipedbench.leaderboard.archive import read_archive, sha256

ROOT = Path(__file__).resolve().parents[2]
RUNS = ROOT / "benchmarks" / "runs"
runner = CliRunner()

# One committed run per method of the paper's table: `bipedbench eval RUN --env
# bipedbench/Walker2d-pybullet-v2` (RESULTS, "On v2"), recorded in RUN/eval_on_v2.json.
ON_V2 = ["paper-v1/td3_rd/s0", "paper-v1/td3_gait/s1", "paper-v1/atd3_gait/s2",
         "paper-v1/atd3_rnn_gait/s0"]  # fmt: skip


def _eval(run: Path, *args: str) -> dict:
    result = runner.invoke(app, ["eval", str(run), *args, "--json", "--device", "cpu"])
    assert result.exit_code == 0, result.output
    return json.loads(result.output[result.output.index("{") :])


@pytest.mark.parametrize("run", ON_V2)
def test_a_committed_run_re_evaluates_on_v2_as_recorded(run):
    recorded = json.loads((RUNS / run / "eval_on_v2.json").read_text())
    got = _eval(RUNS / run, "--env", "bipedbench/Walker2d-pybullet-v2")
    assert got["policy_step"] == recorded["policy_step"]
    # Identical on the CPU that recorded it. Another CPU's float rounding (GRU kernels differ
    # by instruction set) can send a walk down another path: measured on a Zen 1 EPYC, one of
    # ATD3_RNN's ten episodes stumbled (1277.9 instead of 2325.1), the other nine were within
    # 1 %. So: most episodes as recorded, and the median, which one such episode cannot move.
    close = [g == pytest.approx(r, rel=0.02) for g, r in zip(got["returns"], recorded["returns"],
                                                             strict=True)]  # fmt: skip
    assert sum(close) >= 0.8 * len(close), (got["returns"], recorded["returns"])
    median = float(np.median(recorded["returns"]))
    assert float(np.median(got["returns"])) == pytest.approx(median, rel=0.02)


def test_the_mujoco_run_re_evaluates_to_its_best_evaluation():
    run = RUNS / "mujoco-v1/td3_rd/s0"
    with (run / "evaluations.csv").open(newline="") as f:
        best = max(float(r["mean_return"]) for r in csv.DictReader(f))
    assert _eval(run)["mean_return"] == pytest.approx(best, rel=0.02)


def test_every_archived_seed_s_committed_actor_is_its_archive_s():
    """A committed run whose curve is a leaderboard seed's keeps exactly that seed's weights
    (runs that were never submitted, e.g. the Atlas pilot, keep their own)."""
    curves = {}
    for archive in (ROOT / "leaderboard" / "submissions").glob("*.zip"):
        submission, blobs = read_archive(archive)
        for seed in submission["seeds"]:
            curves[json.dumps(seed["evaluations"])] = sha256(blobs[seed["weights"]])
    checked = 0
    for actor in sorted(RUNS.rglob("best_policy.safetensors")):
        with (actor.parent / "evaluations.csv").open(newline="") as f:
            curve = [[int(r["step"]), float(r["mean_return"])] for r in csv.DictReader(f)]
        if json.dumps(curve) in curves:
            assert sha256(actor.read_bytes()) == curves[json.dumps(curve)], actor
            checked += 1
    assert checked >= 15
