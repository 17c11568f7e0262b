"""The Atlas-v2 pilot: TD3 + r^d, 300k steps, seeds 0 and 1, on each simulator, from the
committed run directories (``benchmarks/runs/atlas-pilot-v2/``).

    python -m benchmarks.experiments.atlas_pilot_v2 --write

Per run: its training record (best and last evaluation, ``evaluations.csv``); its best policy
re-evaluated on its own simulator and on the other with this release's verdict (10
deterministic episodes on the run's evaluation seeds: return, length, the fraction that reach
the 4 s limit and that walk); and from a rollout of that policy on its own simulator, the
fraction of steps with both feet in the air and the pelvis's median height. The runs are
trained with::

    bipedbench run --robot atlas --env-version v2 --agent td3 --reward paper_rd \\
        --steps 300000 --threads 1 --backend {mujoco,pybullet} --seed {0,1} --out DIR
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from benchmarks.experiments.atlas_pilot import OTHER, RUNS, re_evaluate, training_record

RESULT = Path(__file__).resolve().parents[1] / "results" / "atlas.md"
START, END = "<!-- atlas_pilot_v2:start -->", "<!-- atlas_pilot_v2:end -->"
PILOT = RUNS / "atlas-pilot-v2"
#: Holding q = 0 for the whole episode (the authors' reset pose): alive 1000, joints at the
#: limit −400 (two straight knees), electricity ≈ 0 (``tests/envs/test_atlas_v2.py``).
STANDING = 600.0


def gait_of(run_dir: Path, backend: str) -> dict:
    """Flight fraction and pelvis height of one rollout of the run's best policy (v2 resets
    without noise: every deterministic episode is this one)."""
    from bipedbench.rollouts.rollout import run_rollout
    from bipedbench.training.environment import make_env
    from bipedbench.training.evaluation import load_run_policy
    from bipedbench.training.runs import trained_env

    env = make_env(trained_env(run_dir))
    try:
        act = load_run_policy(run_dir, env, "best")
        (episode,) = run_rollout(env, act, episodes=1, seed=0)
    finally:
        env.close()
    contacts = episode.foot_contacts[1:]
    return {
        "flight": float((~contacts.any(axis=1)).mean()),
        "single": float((contacts.sum(axis=1) == 1).mean()),
        "pelvis": float(np.median(episode.link_pos[1:, 0, 2])),
        "distance": float(episode.link_pos[-1, 0, 0] - episode.link_pos[0, 0, 0]),
    }


def measure(episodes: int) -> list[dict]:
    from bipedbench.training.runs import read_run_config

    rows = []
    for run_dir in sorted(p.parent for p in PILOT.glob("td3_rd-*-s*/best_policy.safetensors")):
        config = read_run_config(run_dir)
        backend = config.env.backend
        rows.append(
            {
                "run": run_dir.name,
                "backend": backend,
                "seed": config.train.seed,
                **training_record(run_dir),
                "own": re_evaluate(run_dir, backend, episodes),
                "other": re_evaluate(run_dir, OTHER[backend], episodes),
                "gait": gait_of(run_dir, backend),
            }
        )
    return rows


def _cell(e: dict) -> str:
    return (
        f"{e['return']:.1f} ({e['length']:.0f} steps; {e['time_limit']:.0%} reach 4 s, "
        f"{e['walks']:.0%} walk)"
    )


def table(rows: list[dict]) -> str:
    lines = [
        "| simulator | seed | best evaluation in training (step, length) | last "
        "| best policy on its simulator | both feet in the air | one foot down | pelvis height "
        "(median) | distance in the episode | on the other simulator |",
        "|---|---:|---:|---:|---|---:|---:|---:|---:|---|",
    ]
    for r in rows:
        g = r["gait"]
        lines.append(
            f"| {r['backend']} | {r['seed']} | {r['best']:.1f} ({r['best_step']:,}, "
            f"{r['best_length']:.0f}) | {r['last']:.1f} | {_cell(r['own'])} | "
            f"{g['flight']:.0%} | {g['single']:.0%} | {g['pelvis']:.2f} m | "
            f"{g['distance']:.1f} m | {_cell(r['other'])} |"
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
            f"{b}-s{s}"
            for b in ("mujoco", "pybullet")
            for s in (0, 1)
            if not any(r["backend"] == b and r["seed"] == s for r in rows)
        ]
        body = (
            START + "\n## Atlas pilot on Atlas-v2, the paper's robot (TD3 + r^d, 300k steps)\n\n"
            "Command: `python -m benchmarks.experiments.atlas_pilot_v2 --write` (the runs: "
            "its docstring; two at a time in the background, one torch thread each). "
            f"Re-evaluation machine: {cpu_line()}. Run data: `benchmarks/runs/atlas-pilot-v2/`. "
            f"Reference: holding q = 0 the whole episode scores {STANDING:.0f} on both "
            "simulators. The flight and support fractions and the pelvis come from one "
            "rollout of the best policy on its own simulator (v2 resets without noise, so "
            "every deterministic episode is that one).\n\n"
            + text
            + "\n\n"
            + (f"Not yet run: {', '.join(missing)}.\n\n" if missing else "")
            + (args.notes.read_text().strip() + "\n" if args.notes else "")
            + END
        )
        update_results(body, START, END, RESULT)


if __name__ == "__main__":
    main()
