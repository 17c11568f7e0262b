"""Benchmark (not a test): paper-budget training runs and the agents' update speed.

Full runs, one per agent (the paper's budget: 300k steps on Walker2d; ≈ 30 min of updates for
TD3 and ≈ 2 h for ATD3_RNN on a 2-core CPU)::

    python -m benchmarks.experiments.train_agents run --agent td3 --env Walker2d-v5
    python -m benchmarks.experiments.train_agents run --agent atd3_rnn --backend mujoco \
        --robot walker2d

prints and runs ``bipedbench run ... --steps 300000 --out runs/bench-...`` (resume a killed
one with ``bipedbench run --resume runs/bench-...``). Update speed at the paper's sizes::

    python -m benchmarks.experiments.train_agents updates --threads 1
"""

from __future__ import annotations

import argparse
import shlex
import subprocess
import sys

import torch

from benchmarks.lib.isolated_update import update_rate


def updates_per_second(agent: str, obs_dim: int, act_dim: int, seconds: float) -> float:
    """Updates/s of ``agent`` at its default (paper) sizes on random batches of 100."""
    return update_rate(agent, seconds, obs_dim, act_dim)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    run = sub.add_parser("run", help="a paper-budget training run")
    run.add_argument("--agent", default="td3")
    run.add_argument("--env", default=None, help="Gymnasium id (default: --backend/--robot)")
    run.add_argument("--backend", default="mujoco")
    run.add_argument("--robot", default="walker2d")
    run.add_argument("--steps", type=int, default=300_000)
    run.add_argument("--seed", type=int, default=0)
    speed = sub.add_parser("updates", help="updates/s of every agent at the paper's sizes")
    speed.add_argument("--threads", type=int, default=None)
    speed.add_argument("--seconds", type=float, default=10.0)
    args = parser.parse_args()

    if args.command == "updates":
        if args.threads:
            torch.set_num_threads(args.threads)
        for agent in ("td3", "atd3", "atd3_rnn"):
            rate = updates_per_second(agent, 22, 6, args.seconds)
            print(f"{agent}: {rate:.1f} updates/s ({torch.get_num_threads()} threads)")
        return
    where = ["--env", args.env] if args.env else ["--backend", args.backend, "--robot", args.robot]
    name = args.env or f"{args.robot}-{args.backend}"
    command = ["bipedbench", "run", "--agent", args.agent, *where, "--steps", str(args.steps)]
    command += ["--seed", str(args.seed), "--out", f"runs/bench-{args.agent}-{name}-s{args.seed}"]
    print(shlex.join(command), flush=True)
    sys.exit(subprocess.call(command))


if __name__ == "__main__":
    main()
