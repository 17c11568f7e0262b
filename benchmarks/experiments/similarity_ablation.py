"""Which open choice of the gait similarity moves the numbers: the committed Walker2d runs
(the paper's 4 methods × 3 seeds) under the suite's measure, the authors' measure, and each
of the five choices (``bipedbench.analysis.authors_similarity``) switched on its own.

    python -m benchmarks.experiments.similarity_ablation --write

Each run's best policy: ``--episodes`` deterministic episodes (reset seeds 0…N−1, as
``bipedbench analyze``), rolled out once; every measure is computed from the same episodes.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

RUNS = Path(__file__).resolve().parents[1] / "runs" / "paper-v1"
RESULT = Path(__file__).resolve().parents[1] / "results" / "similarity.md"
START, END = "<!-- similarity_ablation:start -->", "<!-- similarity_ablation:end -->"
METHODS = ("td3_rd", "td3_gait", "atd3_gait", "atd3_rnn_gait")
#: The paper's similarity column (Walker2d), in METHODS order.
PAPER = (0.34, 0.38, 0.45, 0.71)


def measures() -> dict:
    from bipedbench.analysis.authors_similarity import AUTHORS, FLIPS, SUITE

    out = {"suite": SUITE, "authors": AUTHORS}
    out.update({f"suite, {k} flipped": f(SUITE) for k, f in FLIPS.items()})
    out.update({f"authors, {k} flipped": f(AUTHORS) for k, f in FLIPS.items()})
    return out


def episodes_of(run: Path, n: int):
    import gymnasium as gym  # noqa: F401

    from bipedbench.rollouts.rollout import run_rollout
    from bipedbench.training.environment import make_env
    from bipedbench.training.evaluation import load_run_policy
    from bipedbench.training.runs import run_env

    env = make_env(run_env(run))
    try:
        act = load_run_policy(run, env, "best")
        eps = run_rollout(env, act, episodes=n, seed=0, policy_name=str(run))
        ranges = env.unwrapped.robot.joint_ranges()
    finally:
        env.close()
    return [e.joint_pos for e in eps], [e.foot_contacts for e in eps], ranges


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--episodes", type=int, default=10)
    parser.add_argument("--write", action="store_true", help=f"write the section into {RESULT}")
    args = parser.parse_args()
    import bipedbench  # noqa: F401
    from bipedbench.analysis.authors_similarity import similarity
    from bipedbench.analysis.gait_similarity import load_human_gait
    from bipedbench.training.provenance import cpu_line

    human = load_human_gait()
    table: dict[str, dict[str, list]] = {m: {k: [] for k in METHODS} for m in measures()}
    knee: dict[str, dict[str, list]] = {m: {k: [] for k in METHODS} for m in measures()}
    for method in METHODS:
        for run in sorted((RUNS / method).glob("s*")):
            q, c, ranges = episodes_of(run, args.episodes)
            for name, choices in measures().items():
                result = similarity(q, c, ranges, choices, human)
                table[name][method].append(result.score)
                knee[name][method].append(result.joints["knee"])
            latest = {k: v[method][-1] for k, v in table.items()}
            print(json.dumps({"run": str(run.relative_to(RUNS)), **latest}), flush=True)
    order = np.argsort(PAPER)
    lines = [
        START,
        "## Gait similarity: the suite's measure, the authors', and each open choice alone",
        "",
        f"Command: `python -m benchmarks.experiments.similarity_ablation --write` "
        f"({args.episodes} episodes per run, reset seeds 0…{args.episodes - 1}; the committed "
        f"runs `benchmarks/runs/paper-v1/<method>/s0-s2`, Walker2d-pybullet-v1); {cpu_line()}. "
        "Each cell: the mean over seeds of the similarity (mean cosine over hip, knee, ankle); "
        "in brackets the knee's cosine. The choices (`bipedbench.analysis.authors_similarity`): "
        "normalised angles, initial-angle subtraction, gait boundaries (median-11 edges vs the "
        "3-step debounce), resampling (Fourier vs linear), legs pooled. 'orders as the paper' "
        "is whether the four methods rank as the paper's 0.34 < 0.38 < 0.45 < 0.71.",
        "",
        "| measure | TD3 + r^d | TD3 + r̂^g | ATD3 + r̂^g | ATD3_RNN + r̂^g | orders as the paper |",
        "|---|---:|---:|---:|---:|:---:|",
        "| the paper | " + " | ".join(f"{p:.2f}" for p in PAPER) + " | — |",
    ]
    for name in measures():
        means = [float(np.mean(table[name][m])) for m in METHODS]
        knees = [float(np.mean(knee[name][m])) for m in METHODS]
        ranked = bool(np.all(np.diff(np.array(means)[order]) > 0))
        cells = " | ".join(f"{s:.2f} ({k:.2f})" for s, k in zip(means, knees, strict=True))
        lines.append(f"| {name} | {cells} | {'yes' if ranked else 'no'} |")
    lines.append(END)
    text = "\n".join(lines)
    print(text)
    if args.write:
        from benchmarks.lib.results_file import update_results

        update_results(text, START, END, RESULT)


if __name__ == "__main__":
    main()
