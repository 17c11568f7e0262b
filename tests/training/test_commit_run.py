"""``tools/commit_run.py``: a finished run kept as the committed runs are, and re-run from it."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from typer.testing import CliRunner

from bipedbench.cli import app
from tests.conftest import train

TOOL = Path(__file__).resolve().parents[2] / "tools" / "commit_run.py"


def test_a_committed_run_keeps_its_actor_and_evaluates_as_the_run(tmp_path: Path):
    run = train(tmp_path / "run", 0)
    kept = tmp_path / "kept"
    done = subprocess.run([sys.executable, str(TOOL), str(run), str(kept)],
                          capture_output=True, text=True, timeout=120)  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert sorted(p.name for p in kept.iterdir()) == [
        "best_policy.json", "best_policy.safetensors", "config.json", "evaluations.csv",
        "summary.json", "train.csv",
    ]  # fmt: skip
    runner = CliRunner()
    scores = [runner.invoke(app, ["eval", str(d), "--episodes", "2"]) for d in (run, kept)]
    assert all(s.exit_code == 0 for s in scores), [s.output for s in scores]
    line = [next(x for x in s.output.splitlines() if "episodes: return" in x) for s in scores]
    assert line[0] == line[1].replace(str(kept), str(run)), line


def test_an_unfinished_run_is_refused(tmp_path: Path):
    (tmp_path / "run").mkdir()
    done = subprocess.run([sys.executable, str(TOOL), str(tmp_path / "run"), str(tmp_path / "k")],
                          capture_output=True, text=True, timeout=120)  # fmt: skip
    assert done.returncode != 0 and "has not finished" in done.stderr
    assert not (tmp_path / "k").exists()
