"""``bipedbench report``: the reward table, the learning curves and the board return."""

from __future__ import annotations

import json
from pathlib import Path

from typer.testing import CliRunner

from bipedbench.cli import app
from bipedbench.training.evaluation import BOARD_FILE, board_return
from tests.conftest import train

runner = CliRunner()


def test_report_with_the_board_return_beside_the_paper_statistic(tmp_path: Path):
    runs = [train(tmp_path / f"s{seed}", seed) for seed in (0, 1)]
    out = tmp_path / "report"
    args = ["report", *map(str, runs), "--out", str(out), "--board-episodes", "3"]
    result = runner.invoke(app, args)
    assert result.exit_code == 0, result.output
    text = (out / "report.md").read_text()
    assert "| env | method | seeds (finished) |" in text, "the paper's statistic table"
    assert "## Board return (a robust statistic)" in text
    row = next(line for line in text.splitlines() if line.startswith("| bipedbench/Walker2d")
               and "IQM" not in line and line.count("|") == 8)  # fmt: skip
    cached = [json.loads((r / BOARD_FILE).read_text()) for r in runs]
    mean = sum(c["mean_return"] for c in cached) / 2
    assert f"| 2 | {mean:.1f} ± " in row, row
    assert all(c["episodes"] == 3 and len(c["returns"]) == 3 for c in cached)
    assert (out / "learning_curves.png").stat().st_size > 5_000


def test_the_board_return_is_the_board_s_protocol_and_cached(tmp_path: Path):
    run = train(tmp_path / "s0", 0)
    first = board_return(run, 2)
    # the same numbers from the file, without running (a changed file is returned as is)
    marked = {**first, "mean_return": 12345.0}
    (run / BOARD_FILE).write_text(json.dumps(marked))
    assert board_return(run, 2)["mean_return"] == 12345.0
    again = board_return(run, 3)  # other episodes: measured anew
    assert again["returns"][:2] == first["returns"], "episode i is the board's, whatever N"


def test_a_walk_recorded_before_falls_were_refused_is_marked(tmp_path: Path):
    from bipedbench.experiments.report import FALLS_NOT_REFUSED, write_report

    runs = Path(__file__).resolve().parents[2] / "benchmarks" / "runs"
    old = runs / "atlas-pilot-v0" / "td3_rd-mujoco-s0"  # 9/10 'walks' that all fall
    new = runs / "atlas-pilot-v1" / "td3_rd-mujoco-s0"  # recorded with time_limit
    for run, mark in ((old, True), (new, False)):
        text = write_report([run], tmp_path / run.parent.name).read_text()
        row = next(line for line in text.splitlines() if line.startswith("| bipedbench/Atlas"))
        assert ("†" in row) is mark, row
        assert "(Webots) at 1M steps |" in row, "300k against the paper's 1M: its budget said"
        assert (FALLS_NOT_REFUSED in text) is mark
