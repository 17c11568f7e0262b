"""The Atlas pilot, v0 against v1: TD3 + r^d, 300k steps, per version, simulator and seed, from
the committed run directories (``benchmarks/runs/atlas-pilot-v0/``, ``atlas-pilot-v1/``).

    python -m benchmarks.experiments.atlas_pilot --write

Each run's training record (its best and last evaluation, the evaluation step the best came
at) is read from its ``evaluations.csv``; its best policy is then re-evaluated with this
release's verdict (``bipedbench eval RUN`` and ``bipedbench eval RUN --backend OTHER``: 10
deterministic episodes, the run's evaluation seeds): the return, the fraction of episodes that
reach the 4 s time limit and the fraction that walk, on its own simulator and on the other.
The runs are trained with::

    bipedbench run --robot atlas --agent td3 --reward paper_rd --steps 300000 --threads 1 \\
        --backend {mujoco,pybullet} --env-version {v0,v1} --seed {0,1} --out DIR
"""

from __future__ import annotations

import argparse
import csv
import json
from pathlib import Path

RUNS = Path(__file__).resolve().parents[1] / "runs"
RESULT = Path(__file__).resolve().parents[1] / "results" / "atlas.md"
START, END = "<!-- atlas_pilot_versions:start -->", "<!-- atlas_pilot_versions:end -->"
OTHER = {"mujoco": "pybullet", "pybullet": "mujoco"}


def pilot_runs() -> list[Path]:
    """Every committed pilot run of TD3 + r^d (``td3_rd-<backend>-s<seed>``), v0 then v1."""
    return sorted(
        p.parent
        for version in ("v0", "v1")
        for p in (RUNS / f"atlas-pilot-{version}").glob("td3_rd-*-s*/best_policy.safetensors")
    )


def training_record(run_dir: Path) -> dict:
    """Best and last evaluation of the run's own training (its ``evaluations.csv``)."""
    with (run_dir / "evaluations.csv").open() as f:
        rows = list(csv.DictReader(f))
    best = max(rows, key=lambda r: float(r["mean_return"]))
    summary = json.loads((run_dir / "summary.json").read_text())
    return {
        "steps": int(rows[-1]["step"]),
        "best": float(best["mean_return"]),
        "best_step": int(best["step"]),
        "best_length": float(best["mean_length"]),
        "last": float(rows[-1]["mean_return"]),
        "last_length": float(rows[-1]["mean_length"]),
        "hours": summary["wall_time"] / 3600,
    }


def re_evaluate(run_dir: Path, backend: str, episodes: int) -> dict:
    """The best policy on ``backend`` with this release's verdict."""
    from bipedbench.training.evaluation import evaluate_run

    _, result, _ = evaluate_run(run_dir, backend=backend, episodes=episodes, device="cpu")
    return {
        "return": result.mean_return,
        "std": result.std_return,
        "length": result.mean_length,
        "time_limit": result.time_limit_fraction,
        "walks": result.walks_fraction,
    }


def measure(episodes: int) -> list[dict]:
    from bipedbench.training.runs import read_run_config

    rows = []
    for run_dir in pilot_runs():
        config = read_run_config(run_dir)
        env = config.env
        rows.append(
            {
                "run": run_dir.relative_to(RUNS).as_posix(),
                "version": env.version,
                "backend": env.backend,
                "seed": config.train.seed,
                **training_record(run_dir),
                "own": re_evaluate(run_dir, env.backend, episodes),
                "other": re_evaluate(run_dir, OTHER[env.backend], episodes),
            }
        )
    return rows


def _cell(e: dict) -> str:
    return (
        f"{e['return']:.1f} ± {e['std']:.1f} ({e['length']:.0f} steps; "
        f"{e['time_limit']:.0%} reach 4 s, {e['walks']:.0%} walk)"
    )


def table(rows: list[dict]) -> str:
    lines = [
        "| version | simulator | seed | steps | best evaluation in training (step, length) "
        "| last | best policy re-evaluated on its simulator | on the other simulator | hours |",
        "|---|---|---:|---:|---:|---:|---|---|---:|",
    ]
    for r in rows:
        lines.append(
            f"| {r['version']} | {r['backend']} | {r['seed']} | {r['steps']:,} | "
            f"{r['best']:.1f} ({r['best_step']:,}, {r['best_length']:.0f}) | {r['last']:.1f} | "
            f"{_cell(r['own'])} | {_cell(r['other'])} | {r['hours']:.2f} |"
        )
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--episodes", type=int, default=10)
    parser.add_argument("--write", action="store_true", help="record in results/atlas.md")
    parser.add_argument("--notes", type=Path, help="a Markdown file of findings to append")
    args = parser.parse_args()
    from bipedbench.training.provenance import cpu_line

    rows = measure(args.episodes)
    text = table(rows)
    print(text)
    if args.write:
        from benchmarks.lib.results_file import update_results

        missing = [
            f"{v}-{b}-s{s}"
            for v in ("v0", "v1")
            for b in ("mujoco", "pybullet")
            for s in (0, 1)
            if not any(r["version"] == v and r["backend"] == b and r["seed"] == s for r in rows)
        ]
        body = (
            START + "\n## Atlas pilot: v0 against v1 (TD3 + r^d, 300k steps, seeds 0 and 1)\n\n"
            "Command: `python -m benchmarks.experiments.atlas_pilot --write` (the runs: its "
            "docstring; they ran two at a time in the background, one torch thread each, "
            "with the foreground work on the same cores, so `hours` is not a speed figure). "
            f"Re-evaluation machine: {cpu_line()}. Run data: `benchmarks/runs/atlas-pilot-v0/`, "
            "`atlas-pilot-v1/`. References (`atlas_exploration`, σ = 0): on v1 holding q = 0 "
            "stands all 1000 steps and scores 599 (alive +1000, joints-at-limit −400: q = 0 "
            "holds joints at the end of their range, electricity −0.7); on v0 holding the "
            "reset pose scores 966–969.\n\n"
            + text
            + "\n\n"
            + (
                f"Not yet run: {', '.join(missing)}.\n\n"
                if missing
                else "Every version × simulator × seed has run.\n\n"
            )
            + (args.notes.read_text().strip() + "\n" if args.notes else "")
            + END
        )
        update_results(body, START, END, RESULT)


if __name__ == "__main__":
    main()
