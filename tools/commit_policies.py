"""Give committed runs their best policy back: each leaderboard archive's actor, written as
``RUN/best_policy.safetensors`` into the committed run directory whose evaluation curve is
that seed's (the archive is read by the leaderboard's bounded reader, hashes checked).

    python tools/commit_policies.py [--runs benchmarks/runs] [--submissions leaderboard/submissions]

A committed run keeps only the actor (a few MB), enough for ``bipedbench eval``, ``analyze``,
``robustness`` and ``rollout`` to re-run it from a fresh clone.
"""

from __future__ import annotations

import argparse
import csv
import json
from pathlib import Path

from bipedbench.leaderboard.archive import read_archive
from bipedbench.training.runs import ACTOR_FILE


def curve(run_dir: Path) -> list[list[float]]:
    with (run_dir / "evaluations.csv").open(newline="") as f:
        return [[int(r["step"]), float(r["mean_return"])] for r in csv.DictReader(f)]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--runs", type=Path, default=Path("benchmarks/runs"))
    parser.add_argument("--submissions", type=Path, default=Path("leaderboard/submissions"))
    args = parser.parse_args()
    runs = [p.parent for p in sorted(args.runs.rglob("config.json"))
            if (p.parent / "evaluations.csv").is_file()]  # fmt: skip
    curves = {run: curve(run) for run in runs}
    for archive in sorted(args.submissions.glob("*.zip")):
        submission, blobs = read_archive(archive)
        for seed in submission["seeds"]:
            matches = [r for r, c in curves.items() if c == seed["evaluations"]]
            for run in matches:
                (run / ACTOR_FILE).write_bytes(blobs[seed["weights"]])
                if not (run / "best_policy.json").is_file():
                    meta = {"step": seed["best_step"], "from": archive.name}
                    (run / "best_policy.json").write_text(json.dumps(meta) + "\n")
                print(f"{archive.name} seed {seed['seed']} -> {run / ACTOR_FILE}")
            if not matches:
                print(f"{archive.name} seed {seed['seed']}: no committed run has its curve")


if __name__ == "__main__":
    main()
