"""Gait-reward terms of a trained policy's rollout on every backend (not a test).

Shows that the gait reward (computed in core from the backend state's foot contacts and
joint angles) fires on real simulator data, the same way on each backend::

    python -m benchmarks.experiments.gait_terms RUN_DIR [--episodes 1] [--seed 0]
"""

from __future__ import annotations

import argparse
from pathlib import Path

from bipedbench.backends import BACKENDS
from bipedbench.rollouts.rollout import gait_analysis, make_env, run_rollout
from bipedbench.training.evaluation import load_run_policy
from bipedbench.training.runs import read_run_config


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run_dir")
    parser.add_argument("--episodes", type=int, default=1)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    robot = read_run_config(Path(args.run_dir)).env.robot
    print(
        "| backend | episode | steps | return (r^d) | right / left heel strikes | "
        "Σ rs | Σ rn | Σ rlhs | Σ rcg | Σ rgs |"
    )
    print("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    for backend in BACKENDS.names():
        env = make_env(robot, backend)
        policy = load_run_policy(args.run_dir, env)
        for ep in run_rollout(env, policy, episodes=args.episodes, seed=args.seed):
            gait = gait_analysis(ep)
            sums = " | ".join(
                f"{gait.terms[t].sum():.2f}" for t in ("rs", "rn", "rlhs", "rcg", "rgs")
            )
            print(
                f"| {backend} | {ep.index} | {ep.n_steps} | {ep.total_return:.1f} | "
                f"{len(gait.right_strikes)} / {len(gait.left_strikes)} | {sums} |"
            )
        env.close()


if __name__ == "__main__":
    main()
