"""What ``--q-error`` costs: the memory of its state reservoir and the time of one true-Q
measurement, on both backends.

The reservoir holds ``states`` exactly restorable snapshots whatever the run's length (a
uniform sample of the transitions so far), so its memory per million transitions is its
memory, full stop. Measured here: the process's resident memory before and after filling a
reservoir of 1,000 snapshots taken along random-action episodes (PyBullet keeps its
``saveState`` copies inside its physics server, in this process), and the time of 1,000
true-Q rollouts of a fixed policy (zero action) from those states::

    python -m benchmarks.perf.q_error_cost --write

With ``--policy-run RUN`` (repeatable; a trained run with ``best_policy.pt``), also the
time of one true-Q measurement of that policy, one rollout at a time against
``--q-error-envs`` rollouts side by side with the policy batched over them
(``true_q_lockstep``, the trainer's way), from ``--policy-states`` states sampled along
``--transitions`` steps of the policy with exploration noise 0.1 (as training does)::

    python -m benchmarks.perf.q_error_cost --policy-run runs/paper/atd3_rnn_rd/s0 --write
"""

from __future__ import annotations

import argparse
import os
import platform
import resource
import time
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import torch

import bipedbench  # noqa: F401
from benchmarks.lib.results_file import update_results
from bipedbench.agents.common import policy_batch
from bipedbench.analysis.q_error import StateReservoir, StoredState, true_q, true_q_lockstep
from bipedbench.rewards.spec import parse_reward_spec
from bipedbench.training.environment import ActionScaler, ObsWindow, make_env
from bipedbench.training.runs import read_run_config, restore_agent

START, END = "<!-- q_error_cost:start -->", "<!-- q_error_cost:end -->"
LOCKSTEP = "<!-- q_error_lockstep:start -->", "<!-- q_error_lockstep:end -->"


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


def cpu_name() -> str:
    with open("/proc/cpuinfo") as f:
        names = [line.split(":", 1)[1].strip() for line in f if line.startswith("model name")]
    return names[0] if names else platform.machine()


def measure_lockstep(
    run: Path, states: int, transitions: int, horizon: int, envs: int
) -> dict[str, Any]:
    """One true-Q measurement of ``run``'s best policy, with 1 env and with ``envs``."""
    config = read_run_config(run)
    env = make_env(config.env)
    agent, step = restore_agent(run, env, "best")
    scale = ActionScaler(env.action_space)
    rng = np.random.default_rng(0)
    reservoir = StateReservoir(states, np.random.default_rng(1))
    window = ObsWindow(agent.window, env.observation_space.shape[0])
    window.reset(env.reset(seed=0)[0])
    for i in range(transitions):
        noise = rng.normal(0.0, 0.1, env.action_space.shape[0])
        action = np.clip(agent.act(window.value) + noise, -1.0, 1.0)
        if (slot := reservoir.offer()) is not None:
            snapshot = env.unwrapped.snapshot()
            reservoir.put(slot, StoredState(snapshot, action, window.value.copy()))
        obs, _, terminated, truncated, _ = env.step(scale(action))
        window.push(obs)
        if terminated or truncated:
            window.reset(env.reset(seed=i)[0])
    offset = parse_reward_spec(config.reward).offset
    pool = [env.unwrapped] + [make_env(config.env).unwrapped for _ in range(envs - 1)]
    out: dict[str, Any] = {"agent": config.agent, "step": step, "gym_id": env.spec.id}
    seconds: dict[int, list[float]] = {1: [], envs: []}
    for k in (1, envs, envs, 1):  # ABBA: drift in the machine's speed hits both alike
        t0 = time.perf_counter()
        trues = true_q_lockstep(
            pool[:k], pool[0], reservoir.states(), policy_batch(agent), 0.99, horizon, offset, scale
        )
        seconds[k].append(time.perf_counter() - t0)
        out[k] = (seconds[k], np.array(trues))
    for e in pool:
        e.close()
    return out


def lockstep_section(args: argparse.Namespace) -> str:
    k = args.q_error_envs
    lines = [
        f"| run | policy | env | states | 1 env | {k} envs side by side | speed-up "
        "| mean true Q (1 / side by side) | max \\|Δ true Q\\| |",
        "|---|---|---|---:|---:|---:|---:|---|---:|",
    ]
    for run in args.policy_run:
        r = measure_lockstep(run, args.policy_states, args.transitions, args.horizon, k)
        (t1, q1), (tk, qk) = r[1], r[k]
        times = lambda t: " + ".join(f"{x:.1f}" for x in t) + " s"  # noqa: E731
        lines.append(
            f"| `{run}` | {r['agent']}, best (step {r['step']:,}) | {r['gym_id']} | "
            f"{len(q1)} | {times(t1)} | {times(tk)} | {sum(t1) / sum(tk):.2f}× | "
            f"{q1.mean():.3f} / {qk.mean():.3f} | {np.abs(q1 - qk).max():.2g} |"
        )
    runs = " ".join(f"--policy-run {r}" for r in args.policy_run)
    return (
        f"{LOCKSTEP[0]}\n## `--q-error`: true-Q rollouts one at a time and side by side\n\n"
        f"Command: `python -m benchmarks.perf.q_error_cost {runs} --policy-states "
        f"{args.policy_states} --transitions {args.transitions} --horizon {args.horizon} "
        f"--q-error-envs {k} --write`. {cpu_name()}, torch "
        f"{torch.__version__}, {torch.get_num_threads()} thread(s), load average "
        f"{os.getloadavg()[0]:.2f} at the end. Each way timed twice, in the order one, side "
        "by side, side by side, one. States sampled along "
        f"{args.transitions:,} steps of the policy with exploration noise 0.1; a rollout runs "
        f"until the robot falls or {args.horizon} steps. Side by side, the policy acts for all "
        "rollouts in one batched call: the same rollouts up to the float rounding of a batched "
        "forward pass, which is what the last column shows.\n\n"
        + "\n".join(lines)
        + f"\n{LOCKSTEP[1]}"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--states", type=int, default=1000)
    parser.add_argument("--transitions", type=int, default=20_000)
    parser.add_argument("--horizon", type=int, default=500)
    parser.add_argument("--write", action="store_true")
    parser.add_argument("--policy-run", type=Path, action="append", default=[])
    parser.add_argument("--policy-states", type=int, default=200)
    parser.add_argument("--q-error-envs", type=int, default=16)
    parser.add_argument("--threads", type=int, default=1)
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    if args.policy_run:
        section = lockstep_section(args)
        print(section)
        if args.write:
            update_results(section, *LOCKSTEP)
        return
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
        f"Command: `python -m benchmarks.perf.q_error_cost --states {args.states} --transitions "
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
