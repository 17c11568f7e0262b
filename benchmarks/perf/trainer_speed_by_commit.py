"""Benchmark: the same training run with the code of several commits, side by side on this
machine — did a change make training slower, or is it the host?

Each commit is checked out into a temporary git worktree (``WORKTREE``: the working tree as
it is) and runs the same ``bipedbench run`` in a subprocess with that tree first on
``PYTHONPATH``: TD3 on r^d on ``bipedbench/Walker2d-mujoco-v0`` (the env every commit has),
seed 0, one torch thread, ``--steps`` steps of which ``--start-steps`` random, one
evaluation episode at the end. The commits take turns in ABBA order over ``--rounds``
rounds, so a change of machine load hits them alike. Reported per commit: the median
end-to-end wall time of the process, and the learning phase's steps/s read from its
``train.csv`` (episodes after the random steps, acting and updating). Usage::

    python -m benchmarks.perf.trainer_speed_by_commit --commits 0e7db30,1f5a553,WORKTREE --write

The trees share this environment's installed packages (torch, simulators); only
bipedbench's own code differs.
"""

from __future__ import annotations

import argparse
import csv
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from benchmarks.lib.results_file import update_results
from bipedbench.training.provenance import cpu_line

ROOT = Path(__file__).resolve().parents[2]
START, END = "<!-- trainer_speed_by_commit:start -->", "<!-- trainer_speed_by_commit:end -->"
ENV_START, ENV_END = "<!-- env_speed_by_commit:start -->", "<!-- env_speed_by_commit:end -->"


def checkout(commit: str, into: Path) -> Path:
    """A tree with ``commit``'s code (``WORKTREE``: this checkout itself), in which
    ``bipedbench.agents`` and ``bipedbench.backends`` resolve to its own folders."""
    if commit == "WORKTREE":
        tree = ROOT
    else:
        tree = into / commit
        subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "--detach", "-q", str(tree),
                        commit], check=True)  # fmt: skip
    for name in ("agents", "backends"):  # the repository's package-dir mapping, by hand
        link = tree / "bipedbench" / name
        if commit != "WORKTREE" and not link.exists():
            link.symlink_to(tree / name, target_is_directory=True)
    return tree


def one_run(tree: Path, steps: int, start_steps: int, out: Path) -> tuple[float, float]:
    """(wall seconds of the process, learning-phase env steps/s from its train.csv)."""
    env = {**os.environ, "PYTHONPATH": str(tree)}
    if tree == ROOT:
        env.pop("PYTHONPATH")
    cmd = [sys.executable, "-m", "bipedbench.cli", "run", "--backend", "mujoco", "--agent",
           "td3", "--reward", "default", "--seed", "0", "--steps", str(steps), "--start-steps",
           str(start_steps), "--eval-every", str(steps), "--eval-episodes", "1", "--threads",
           "1", "--no-progress", "--out", str(out)]  # fmt: skip
    if _has_env_version(tree):
        cmd += ["--env-version", "v0"]
    t0 = time.perf_counter()
    subprocess.run(cmd, cwd=tree, env=env, check=True, capture_output=True)
    wall = time.perf_counter() - t0
    with (out / "train.csv").open() as f:
        rows = [r for r in csv.DictReader(f) if int(r["step"]) > start_steps]
    learn_steps = int(rows[-1]["step"]) - int(rows[0]["step"])
    learn_time = float(rows[-1]["wall_time"]) - float(rows[0]["wall_time"])
    return wall, learn_steps / learn_time


def _has_env_version(tree: Path) -> bool:
    """Whether this tree's ``run`` has ``--env-version`` (later commits: v2 is the default)."""
    cli = tree / "bipedbench" / "cli"
    source = (cli / "train.py") if cli.is_dir() else tree / "bipedbench" / "cli.py"
    return "env_version" in source.read_text()


ENV_PROBE = """
import sys, time
import gymnasium as gym
import numpy as np
import bipedbench
env = gym.make("bipedbench/Walker2d-mujoco-v0")
actions = np.random.default_rng(0).uniform(-1, 1, (int(sys.argv[1]), 6))
env.reset(seed=0)
t0 = time.perf_counter()
for a in actions:
    _, _, terminated, truncated, _ = env.step(a)
    if terminated or truncated:
        env.reset()
print(len(actions) / (time.perf_counter() - t0))
"""


def env_run(tree: Path, steps: int) -> tuple[float, float]:
    """(wall seconds, env steps/s) of ``steps`` random-action steps of Walker2d-mujoco-v0 with
    ``tree``'s code, in a subprocess (the env every commit has; resets included)."""
    env = {**os.environ, "PYTHONPATH": str(tree)}
    if tree == ROOT:
        env.pop("PYTHONPATH")
    t0 = time.perf_counter()
    done = subprocess.run([sys.executable, "-c", ENV_PROBE, str(steps)], cwd=tree, env=env,
                          check=True, capture_output=True, text=True)  # fmt: skip
    return time.perf_counter() - t0, float(done.stdout.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--commits", default="WORKTREE", help="comma-separated; WORKTREE = this")
    parser.add_argument("--rounds", type=int, default=2)
    parser.add_argument("--steps", type=int, default=6_000)
    parser.add_argument("--start-steps", type=int, default=1_000)
    parser.add_argument("--what", choices=("trainer", "env"), default="trainer",
                        help="env: the env step alone (--steps random actions)")  # fmt: skip
    parser.add_argument("--write", action="store_true", help="replace the results section")
    args = parser.parse_args()
    start, end = (START, END) if args.what == "trainer" else (ENV_START, ENV_END)
    commits = args.commits.split(",")
    load = os.getloadavg()
    with tempfile.TemporaryDirectory() as tmp:
        trees = {c: checkout(c, Path(tmp)) for c in commits}
        results: dict[str, list[tuple[float, float]]] = {c: [] for c in commits}
        try:
            for r in range(args.rounds):
                order = commits if r % 2 == 0 else commits[::-1]
                for c in order:
                    out = Path(tmp) / f"run-{c}-{r}"
                    if args.what == "env":
                        results[c].append(env_run(trees[c], args.steps))
                    else:
                        results[c].append(one_run(trees[c], args.steps, args.start_steps, out))
                    print(f"round {r}: {c}: {results[c][-1][0]:.1f} s, "
                          f"{results[c][-1][1]:.1f} steps/s", flush=True)  # fmt: skip
        finally:
            for c, tree in trees.items():
                if c != "WORKTREE":
                    subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force",
                                    str(tree)], check=False)  # fmt: skip
    base = statistics.median(s for _, s in results[commits[0]])
    what = (
        "## Trainer speed by commit: the same TD3 run with each commit's code"
        if args.what == "trainer"
        else "## Env step speed by commit: Walker2d-mujoco-v0 with each commit's code"
    )
    how = (
        "TD3 on r^d, Walker2d-mujoco-v0, seed 0, 1 torch thread"
        if args.what == "trainer"
        else f"{args.steps:,} random-action steps of Walker2d-mujoco-v0, resets included"
    )
    lines = [
        start,
        what,
        "",
        f"Command: `python -m benchmarks.perf.trainer_speed_by_commit --what {args.what} "
        f"--commits {args.commits} --rounds {args.rounds} --steps {args.steps} "
        f"--start-steps {args.start_steps} --write` ({how}, one subprocess per run, ABBA "
        f"order). Machine: {cpu_line()}, load average {load[0]:.2f} at the start; Python "
        f"{platform.python_version()}. `WORKTREE` is the commit of this section.",
        "",
        f"| commit | wall time (s, median of {args.rounds}) | "
        f"{'learning steps/s' if args.what == 'trainer' else 'env steps/s'} (median) | "
        f"× {commits[0]} | each round (steps/s) |",
        "|---|---:|---:|---:|---|",
    ]
    for c in commits:
        wall = statistics.median(w for w, _ in results[c])
        rate = statistics.median(s for _, s in results[c])
        each = ", ".join(f"{s:.1f}" for _, s in results[c])
        lines.append(f"| {c} | {wall:.1f} | {rate:.1f} | {rate / base:.2f}× | {each} |")
    lines.append(end)
    section = "\n".join(lines) + "\n"
    print(section)
    if args.write:
        update_results(section, start, end)


if __name__ == "__main__":
    main()
