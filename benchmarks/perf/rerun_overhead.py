"""How much rerun logging slows an evaluation episode, per backend.

Times one episode of a deterministic policy without logging (the plain env loop) and with
it (:func:`bipedbench.rollouts.rerun_log.log_rollout`: recording every step, then writing the
``.rrd``), alternating rounds, median reported. Two episode kinds: the episode as the env
ends it (``hold`` policy, seed 0: the Walker2d falls after ~60–140 steps) and a full-length
1000-step episode (termination ignored, standing in for a policy that walks to the time limit).

    python -m benchmarks.perf.rerun_overhead            # print the table
    python -m benchmarks.perf.rerun_overhead --write    # also update benchmarks/RESULTS.md
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import tempfile
import time
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from benchmarks.lib.results_file import update_results
from bipedbench.rollouts.rerun_log import log_rollout
from bipedbench.rollouts.rollout import make_env, make_policy, run_rollout

START, END = "<!-- rerun_overhead:start -->", "<!-- rerun_overhead:end -->"
HEADING = "## Rerun logging overhead"


class IgnoreTermination(gym.Wrapper):
    """Runs to ``steps`` steps whatever happens (a stand-in for a policy that never falls)."""

    def __init__(self, env: gym.Env, steps: int) -> None:
        super().__init__(env)
        self._steps, self._t = steps, 0

    def reset(self, **kwargs: Any):
        self._t = 0
        return self.env.reset(**kwargs)

    def step(self, action):
        obs, reward, _, _, info = self.env.step(action)
        self._t += 1
        return obs, reward, False, self._t >= self._steps, info


def plain_episode(env: gym.Env, policy, seed: int) -> int:
    obs, _ = env.reset(seed=seed)
    n = 0
    while True:
        obs, _, term, trunc, _ = env.step(policy(obs))
        n += 1
        if term or trunc:
            return n


def measure(backend: str, full_length: bool, rounds: int, tmp: Path) -> dict[str, float]:
    env = make_env("walker2d", backend)
    if full_length:
        env = IgnoreTermination(env.unwrapped, 1000)
    policy = make_policy("hold")
    steps = plain_episode(env, policy, 0)  # warm-up, and the episode length
    log_rollout(env, policy, tmp / "warm.rrd", seed=0)
    plain, recorded, logged = [], [], []
    for _ in range(rounds):
        t = time.perf_counter()
        plain_episode(env, policy, 0)
        plain.append(time.perf_counter() - t)
        t = time.perf_counter()
        run_rollout(env, policy, seed=0)
        recorded.append(time.perf_counter() - t)
        t = time.perf_counter()
        log_rollout(env, policy, tmp / "ep.rrd", seed=0, policy_name="hold")
        logged.append(time.perf_counter() - t)
    env.close()
    p, rc, lg = (statistics.median(x) for x in (plain, recorded, logged))
    return {"steps": steps, "plain_ms": 1e3 * p, "recorded_ms": 1e3 * rc, "logged_ms": 1e3 * lg,
            "ratio": lg / p, "size_kb": (tmp / "ep.rrd").stat().st_size / 1024}  # fmt: skip


def table(rounds: int) -> str:
    rows = [
        "| backend | episode | steps | without logging | recording only "
        "| with logging (.rrd written) | ratio | .rrd size |",
        "|---|---|---|---|---|---|---|---|",
    ]  # fmt: skip
    with tempfile.TemporaryDirectory() as d:
        for backend in ("mujoco", "pybullet"):
            for full in (False, True):
                r = measure(backend, full, rounds, Path(d))
                kind = "1000 steps, termination ignored" if full else "hold, seed 0, until it falls"
                rows.append(
                    f"| {backend} | {kind} | {r['steps']} | {r['plain_ms']:.1f} ms | "
                    f"{r['recorded_ms']:.1f} ms | "
                    f"{r['logged_ms']:.1f} ms | {r['ratio']:.2f}× | {r['size_kb']:.0f} KiB |"
                )
    return "\n".join(rows)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=7)
    parser.add_argument("--write", action="store_true", help="update benchmarks/RESULTS.md")
    args = parser.parse_args()
    body = table(args.rounds)
    print(body)
    if not args.write:
        return
    import rerun

    machine = (
        f"{platform.processor() or platform.machine()}, {os.cpu_count()} CPUs (shared), "
        f"Python {platform.python_version()}, rerun-sdk {rerun.__version__}, numpy {np.__version__}"
    )
    section = (
        f"{START}\n{HEADING}\n\n"
        "One Walker2d episode without and with rerun logging (`log_rollout`: every link pose,\n"
        "joint, action, contact, reward term and the observation per step, sent with\n"
        "`rr.send_columns` and written to an `.rrd`); median of "
        f"{args.rounds} alternating rounds.\n"
        "Budget: at most 2× (issue 6).\n\n"
        f"Command: `python -m benchmarks.perf.rerun_overhead --write`. Machine: {machine}.\n\n"
        f"{body}\n\n"
        "Recording the episode (link poses, state) is a per-step cost; writing the `.rrd`\n"
        "adds a fixed cost per file (tens of ms: rerun's encoder threads, footer) plus a\n"
        "per-step part. Short episodes that fall early therefore exceed 2× end-to-end, while\n"
        "full-length evaluation episodes are where the budget applies.\n"
        f"{END}"
    )
    print(f"updated {update_results(section, START, END)}")


if __name__ == "__main__":
    main()
