"""The Atlas column on Atlas-pybullet-v2, the paper's robot, at 300k steps: the paper's four
methods, from the committed run directories.

    python -m benchmarks.experiments.atlas_column_v2 --write

Runs: TD3 + r^d's seeds 0 and 1 are the v2 pilot's PyBullet pair
(``benchmarks/runs/atlas-pilot-v2/``); the others are in ``benchmarks/runs/atlas-v2-column/``,
each trained with::

    bipedbench run --robot atlas --env-version v2 --agent {td3,atd3,atd3_rnn} \\
        --reward {paper_rd,paper} --steps 300000 --threads 1 --backend pybullet --seed S --out DIR

Per run, measured here: the best policy on its own simulator and on MuJoCo (1 deterministic
episode each: v2 resets without noise, so every deterministic episode is that one), its flight
fraction, pelvis height and distance. Read from the run directory, as ``bipedbench report
--similarity --board-episodes 100`` and ``bipedbench robustness`` wrote them: the board return
and walking board episodes (``board_return.json``), both similarity measures
(``analysis/gait_similarity.json``), the robustness score (``robustness/robustness.json``).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from benchmarks.experiments.atlas_pilot import RUNS, re_evaluate, training_record
from benchmarks.experiments.atlas_pilot_v2 import gait_of

RESULT = Path(__file__).resolve().parents[1] / "results" / "atlas.md"
START, END = "<!-- atlas_column_v2:start -->", "<!-- atlas_column_v2:end -->"
#: Each paper method's runs (``bipedbench.experiments.paper.METHODS``): globs under
#: benchmarks/runs/ (TD3 + r^d's seeds 0 and 1 are the pilot's).
RUN_GLOBS = {
    "td3_rd": ("atlas-pilot-v2/td3_rd-pybullet-s*", "atlas-v2-column/td3_rd-pybullet-s*"),
    "td3_gait": ("atlas-v2-column/td3_paper-pybullet-s*",),
    "atd3_gait": ("atlas-v2-column/atd3_paper-pybullet-s*",),
    "atd3_rnn_gait": ("atlas-v2-column/atd3_rnn_paper-pybullet-s*",),
}


def _read(path: Path) -> dict | None:
    return json.loads(path.read_text()) if path.is_file() else None


def measure_run(run_dir: Path) -> dict:
    from bipedbench.training.runs import read_run_config

    board = _read(run_dir / "board_return.json")
    similarity = _read(run_dir / "analysis" / "gait_similarity.json")
    robustness = _read(run_dir / "robustness" / "robustness.json")
    return {
        "run": run_dir.relative_to(RUNS).as_posix(),
        "seed": read_run_config(run_dir).train.seed,
        **training_record(run_dir),
        "own": re_evaluate(run_dir, "pybullet", 1),
        "mujoco": re_evaluate(run_dir, "mujoco", 1),
        "gait": gait_of(run_dir, "pybullet"),
        "board": None if board is None else (board["mean_return"], board["walks"]),
        "similarity": None
        if similarity is None
        else (similarity["score"], similarity["authors"]["score"]),
        "robustness": None if robustness is None else robustness["score"],
    }


def measure() -> dict[str, list[dict]]:
    out = {}
    for method, patterns in RUN_GLOBS.items():
        runs = [measure_run(p.parent) for g in patterns for p in RUNS.glob(f"{g}/summary.json")]
        out[method] = sorted(runs, key=lambda r: r["seed"])
    return out


def _paper(method: str) -> str:
    """The paper's Atlas figures for ``method``: return mean ± SD, similarity."""
    from bipedbench.experiments.paper import REWARD_TABLE, SIMILARITY

    mean, sd = REWARD_TABLE["atlas"][method]
    return f"{mean:.2f} ± {sd:.2f}, {SIMILARITY['atlas'][method]:.2f}"


def _spread(values: list[float]) -> str:
    if len(values) == 1:
        return f"{values[0]:.1f}"
    return f"{np.mean(values):.1f} ± {np.std(values):.1f}"


def _each(runs: list[dict], cell) -> str:
    return ", ".join(cell(r) for r in runs) if runs else "—"


def _walking(r: dict) -> str:
    return f"{r['board'][1]:.0%}" if r["board"] else "—"


def _similarity(r: dict) -> str:
    return "{:.2f} / {:.2f}".format(*r["similarity"]) if r["similarity"] else "—"


def table(rows: dict[str, list[dict]]) -> str:
    lines = [
        "| method | seeds | highest test return (paper's statistic) | board return (100 episodes)"
        " | walking board episodes | episode length (of 1000) | both feet in the air "
        "| pelvis height (median; 0.93 m standing) | distance | on MuJoCo "
        "| similarity: suite / authors' measure | robustness "
        "| hours of one core | paper (Webots, 1M steps, 5 seeds): return, similarity |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---|---:|---:|---|",
    ]
    from bipedbench.experiments.paper import METHODS

    for method, runs in rows.items():
        paper, label = _paper(method), METHODS[method].label
        if not runs:
            lines.append(f"| {label} | 0 | not run | | | | | | | | | | | {paper} |")
            continue
        best = [r["best"] for r in runs]
        boards = [r["board"][0] for r in runs if r["board"]]
        seeds = ", ".join(str(r["seed"]) for r in runs)
        board = "—" if len(boards) < len(runs) else _spread(boards)
        cells = [
            f"{_spread(best)} ({', '.join(f'{b:.1f}' for b in best)})",
            board,
            _each(runs, _walking),
            _each(runs, lambda r: f"{r['own']['length']:.0f}"),
            _each(runs, lambda r: f"{r['gait']['flight']:.0%}"),
            _each(runs, lambda r: f"{r['gait']['pelvis']:.2f} m"),
            _each(runs, lambda r: f"{r['gait']['distance']:.1f} m"),
            _each(runs, lambda r: f"{r['mujoco']['return']:.1f}"),
            _each(runs, _similarity),
            _each(runs, lambda r: "—" if r["robustness"] is None else f"{r['robustness']:.3f}"),
            _each(runs, lambda r: f"{r['hours']:.1f}"),
        ]
        lines.append(f"| {label} | {len(runs)} ({seeds}) | " + " | ".join(cells) + f" | {paper} |")
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--write", action="store_true", help="record in results/atlas.md")
    parser.add_argument("--notes", type=Path, help="a Markdown file of findings to append")
    args = parser.parse_args()
    from bipedbench.training.provenance import cpu_line

    text = table(measure())
    print(text)
    if args.write:
        from benchmarks.lib.results_file import update_results

        body = (
            START
            + "\n## The Atlas column on Atlas-v2, the paper's robot (PyBullet, 300k steps)\n\n"
            "Command: `python -m benchmarks.experiments.atlas_column_v2 --write` (the runs: its "
            "docstring; two at a time in the background, one torch thread each). Re-evaluation "
            f"machine: {cpu_line()}. Run data: `benchmarks/runs/atlas-v2-column/` (report: "
            "[report.md](../runs/atlas-v2-column/report.md)); the board: "
            "`leaderboard/LEADERBOARD.md`, table Atlas-pybullet-v2. Per seed, in seed order; "
            "± is the SD over seeds. The paper's runs are 1M steps in Webots: no row here is "
            "the paper's protocol.\n\n"
            + text
            + "\n\n"
            + (args.notes.read_text().strip() + "\n" if args.notes else "")
            + END
        )
        update_results(body, START, END, RESULT)


if __name__ == "__main__":
    main()
