"""Learning-curve report of paper-budget training runs, beside the paper's figures.

Reads the run directories written by ``bipedbench run`` (started, e.g., with
``benchmarks/experiments/train_agents.py run ...``), copies each run's ``config.json`` and
``evaluations.csv`` into ``benchmarks/runs/<name>/`` (so the data lives in the repo), draws
``benchmarks/learning_curves.png`` and, with ``--write``, replaces the ``learning`` section
of ``benchmarks/RESULTS.md``::

    python -m benchmarks.experiments.learning_report runs/td3-walker2d-mujoco-s0 \
        runs/atd3_rnn-... --write

A run that was stopped early is reported as far as it got, with the command that finishes
it (``bipedbench run --resume DIR``).
"""

from __future__ import annotations

import argparse
import csv
import json
import shlex
import shutil
from pathlib import Path

from benchmarks.lib.results_file import update_results
from bipedbench.figures import pyplot, save

plt = pyplot()

HERE = Path(__file__).resolve().parents[1]  # benchmarks/
START, END = "<!-- learning:start -->", "<!-- learning:end -->"

# The paper's statistic: highest test reward, mean ± SD over 5 seeds, Roboschool Walker2d
# (PyBullet), 0.3 M steps.
PAPER_WALKER2D = {
    "td3": "1592.06 ± 578.32 (TD3 + r^d)",
    "atd3": "1994.40 ± 147.55 (ATD3 + r^d + r̂^g)",
    "atd3_rnn": "2280.06 ± 71.46 (ATD3_RNN + r^d + r̂^g)",
}


def read_run(run_dir: Path) -> tuple[dict, list[dict[str, float]], str]:
    """The run config, its evaluation rows and the command that started it."""
    saved = json.loads((run_dir / "config.json").read_text())
    with (run_dir / "evaluations.csv").open() as f:
        rows = [{k: float(v) for k, v in row.items()} for row in csv.DictReader(f)]
    argv = saved.get("command") or ["?"]
    command = shlex.join(["bipedbench", *argv[1:]]) if argv != ["?"] else "not recorded"
    return saved["run"], rows, command


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("runs", nargs="+", type=Path, help="run directories")
    parser.add_argument("--write", action="store_true", help="update benchmarks/RESULTS.md")
    args = parser.parse_args()

    lines = [
        "| run | env | reward | steps done / planned | best eval (step) | last eval | wall time "
        "| paper (Walker2d, 0.3 M, 5 seeds) |",
        "|---|---|---|---:|---:|---:|---:|---|",
    ]
    commands: list[str] = []
    fig, ax = plt.subplots(figsize=(8, 4.5))
    for run_dir in args.runs:
        config, rows, command = read_run(run_dir)
        commands.append(f"- {run_dir.name}: `{command}`")
        name = run_dir.name
        dest = HERE / "runs" / name
        dest.mkdir(parents=True, exist_ok=True)
        for f in ("config.json", "evaluations.csv"):
            shutil.copyfile(run_dir / f, dest / f)
        env = config["env"]
        env_name = env.get("env") or f"{env['robot']} on {env['backend']}"
        planned = config["train"]["steps"]
        best = max(rows, key=lambda r: r["mean_return"])
        last = rows[-1]
        paper = PAPER_WALKER2D.get(config["agent"], "—") if env.get("robot") == "walker2d" else "—"
        lines.append(
            f"| {name} | {env_name} | {config['reward']} | {int(last['step']):,} / {planned:,} | "
            f"{best['mean_return']:.1f} ± {best['std_return']:.1f} ({int(best['step']):,}) | "
            f"{last['mean_return']:.1f} | {last['wall_time'] / 60:.0f} min | {paper} |"
        )
        ax.plot(
            [r["step"] for r in rows],
            [r["mean_return"] for r in rows],
            label=f"{config['agent']} ({env_name})",
        )
    ax.set_xlabel("environment steps")
    ax.set_ylabel("mean evaluation return (10 episodes, r^d)")
    ax.grid(alpha=0.3)
    ax.legend()
    save(fig, HERE / "learning_curves.png")

    report = "\n".join(
        [
            START,
            "## Learning (paper-budget runs)",
            "",
            "Command: `python -m benchmarks.experiments.learning_report "
            + " ".join(str(p) for p in args.runs)
            + " --write`. A run stopped early finishes with `bipedbench run --resume DIR`. "
            "Data: `benchmarks/runs/`; curves: `benchmarks/learning_curves.png`.",
            "",
            "One seed each, default reward, on the simulator in the env column — the paper's"
            " numbers come from Roboschool (PyBullet) with 5 seeds and, for ATD3 and ATD3_RNN,"
            " the gait reward; they are shown for orientation, not as a like-for-like"
            " comparison. Returns from different simulators are not comparable with each other.",
            "",
            *lines,
            "",
            "Each run's command (from its `config.json`):",
            "",
            *commands,
            END,
        ]
    )
    print(report)
    if args.write:
        update_results(report, START, END)


if __name__ == "__main__":
    main()
