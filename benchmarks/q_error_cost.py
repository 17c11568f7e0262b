"""What ``--q-error`` costs: the memory of its state reservoir and the time of one true-Q
measurement, on both backends.

The reservoir holds ``states`` exactly restorable snapshots whatever the run's length (a
uniform sample of the transitions so far), so its memory per million transitions is its
memory, full stop. Measured here: the process's resident memory before and after filling a
reservoir of 1,000 snapshots taken along random-action episodes (PyBullet keeps its
``saveState`` copies inside its physics server, in this process), and the time of 1,000
true-Q rollouts of a fixed policy (zero action) from those states::

    python benchmarks/q_error_cost.py --write
"""

from __future__ import annotations

import argparse
import platform
import resource
import time

import gymnasium as gym
import numpy as np
from results_file import update_results

import bipedbench  # noqa: F401
from bipedbench.analysis.q_error import StateReservoir, StoredState, true_q

START, END = "<!-- q_error_cost:start -->", "<!-- q_error_cost:end -->"


def rss_bytes() -> int:
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) * 1024
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024


def measure(backend: str, states: int, transitions: int, horizon: int) -> dict[str, float]:
    env = gym.make(f"bipedbench/Walker2d-{backend}-v1").unwrapped
    rng = np.random.default_rng(0)
    reservoir = StateReservoir(states, np.random.default_rng(1))
    env.reset(seed=0)
    before = rss_bytes()
    for i in range(transitions):
        action = rng.uniform(-1, 1, 6)
        slot = reservoir.offer()
        if slot is not None:
            reservoir.put(slot, StoredState(env.snapshot(), action, np.zeros((1, 22), np.float32)))
        _, _, term, _, _ = env.step(action)
        if term:
            env.reset(seed=i)
    after = rss_bytes()
    t0 = time.perf_counter()
    for s in reservoir.states():
        true_q(env, s, lambda w: np.zeros(6), 0.99, horizon)
    seconds = time.perf_counter() - t0
    env.close()
    return {"bytes": after - before, "seconds": seconds, "states": len(reservoir.states())}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--states", type=int, default=1000)
    parser.add_argument("--transitions", type=int, default=20_000)
    parser.add_argument("--horizon", type=int, default=500)
    parser.add_argument("--write", action="store_true")
    args = parser.parse_args()
    lines = [
        "| backend | states kept | transitions offered | reservoir memory (RSS growth) "
        "| per state | one true-Q measurement (zero-action rollouts) |",
        "|---|---:|---:|---:|---:|---:|",
    ]
    for backend in ("mujoco", "pybullet"):
        r = measure(backend, args.states, args.transitions, args.horizon)
        lines.append(
            f"| {backend} | {r['states']} | {args.transitions:,} | {r['bytes'] / 2**20:.1f} MiB "
            f"| {r['bytes'] / max(r['states'], 1) / 1024:.1f} KiB | {r['seconds']:.1f} s |"
        )
    table = "\n".join(lines)
    section = (
        f"{START}\n## `--q-error`: reservoir memory and measurement time\n\n"
        f"Command: `python benchmarks/q_error_cost.py --states {args.states} --transitions "
        f"{args.transitions} --horizon {args.horizon} --write`. Python "
        f"{platform.python_version()}, {platform.machine()}. The reservoir keeps "
        f"{args.states} states however long the run, so this is also its cost per million "
        "transitions. A zero-action walker falls within ≈ 40 steps, so the rollouts here are "
        "short; a walking policy runs the full horizon (≈ 500 steps per state).\n\n"
        f"{table}\n{END}"
    )
    print(section)
    if args.write:
        update_results(section, START, END)


if __name__ == "__main__":
    main()
