"""Push recovery: the largest push a trained policy survives in ≥ 8 of 10 episodes.

For each backend and direction, a bisection over the impulse (N s along ±x on the torso at
control step 200, ``bipedbench.experiments.robustness.PUSH_STEP``) between 0 and
``--high``; each probe is
10 deterministic episodes, and one survives when it does not fall before its end::

    python -m benchmarks.experiments.push_recovery RUN_DIR [--write]
"""

from __future__ import annotations

import argparse
from pathlib import Path

from benchmarks.lib.results_file import update_results
from bipedbench.experiments.robustness import PUSH_STEP, push_recovery

START, END = "<!-- push_recovery:start -->", "<!-- push_recovery:end -->"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("run_dir", type=Path)
    parser.add_argument("--backends", default="pybullet,mujoco")
    parser.add_argument("--high", type=float, default=200.0)
    parser.add_argument("--iterations", type=int, default=7)
    parser.add_argument("--write", action="store_true")
    args = parser.parse_args()
    lines = [
        "| backend | direction | survives (N s) | fails (N s) "
        "| probes (impulse: episodes survived of 10) |",
        "|---|---|---:|---:|---|",
    ]
    for backend in args.backends.split(","):
        for direction in ("forward", "backward"):
            r = push_recovery(args.run_dir, backend, direction, high=args.high,
                              iterations=args.iterations)  # fmt: skip
            probes = ", ".join(f"{i:.1f}: {n}" for i, n in r.probes)
            lines.append(
                f"| {backend} | {direction} | {r.survived:.1f} | {r.failed:.1f} | {probes} |"
            )
    table = "\n".join(lines)
    section = (
        f"{START}\n## Push recovery\n\n"
        "Command: `python -m benchmarks.experiments.push_recovery "
        f"{args.run_dir} --high {args.high} "
        f"--iterations {args.iterations} --write`. The run's best policy; push at control step "
        f"{PUSH_STEP}; ≥ 8 of 10 episodes must not fall.\n\n{table}\n{END}"
    )
    print(section)
    if args.write:
        update_results(section, START, END)


if __name__ == "__main__":
    main()
