"""Env steps per second of every bipedbench env, beside its references, in one run.

Random actions (drawn beforehand), resets included, one process, one thread. For each
robot it also times the raw simulator on the same model (set the actuators, take the
physics substeps of one control step; no observation, reward or Python env around it),
and gymnasium's ``Walker2d-v5`` as the reference env. Rounds alternate between the
candidates so that machine noise hits all of them alike; the median round is reported.

    python -m benchmarks.perf.env_throughput               # print the table
    python -m benchmarks.perf.env_throughput --write       # also update benchmarks/RESULTS.md
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import time
from collections.abc import Callable
from pathlib import Path

import gymnasium as gym
import numpy as np

import bipedbench
from benchmarks.lib.results_file import update_results
from bipedbench.backends import make_backend
from bipedbench.robots.registry import ROBOTS

START, END = "<!-- env_throughput:start -->", "<!-- env_throughput:end -->"


def time_env(env_id: str, actions: np.ndarray) -> float:
    env = gym.make(env_id)
    env.reset(seed=0)
    start = time.perf_counter()
    for a in actions:
        _, _, term, trunc, _ = env.step(a)
        if term or trunc:
            env.reset()
    rate = len(actions) / (time.perf_counter() - start)
    env.close()
    return rate


def time_raw_mujoco(robot: str, actions: np.ndarray) -> float:
    import mujoco

    backend = make_backend("mujoco", ROBOTS.get(robot).model("v0").description)
    model, data = backend.physics.model.ptr, backend.physics.data.ptr
    substeps = backend.robot.substeps
    backend.reset(np.zeros(6))
    start = time.perf_counter()
    for a in actions:
        data.ctrl[:] = a
        mujoco.mj_step(model, data, substeps)
    rate = len(actions) / (time.perf_counter() - start)
    backend.close()
    return rate


def time_raw_pybullet(robot: str, actions: np.ndarray) -> float:
    import pybullet

    backend = make_backend("pybullet", ROBOTS.get(robot).model("v0").description)
    p, body, joints = backend.client, backend.body_id, backend.joint_indices
    scale = np.array(
        [getattr(a, "max_torque", getattr(a, "effort", 0.0)) for a in backend.robot.actuators]
    )
    substeps = backend.robot.substeps
    backend.reset(np.zeros(6))
    start = time.perf_counter()
    for a in actions:
        torque = a * scale
        for _ in range(substeps):
            p.setJointMotorControlArray(body, joints, pybullet.TORQUE_CONTROL, forces=torque)
            p.stepSimulation()
    rate = len(actions) / (time.perf_counter() - start)
    backend.close()
    return rate


def machine() -> str:
    cpu = platform.processor() or "unknown CPU"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    import mujoco
    import pybullet

    load = ", ".join(f"{x:.2f}" for x in os.getloadavg())
    return (
        f"{cpu}, {os.cpu_count()} logical CPUs, load average {load} at the start "
        "(other processes share the machine: compare ratios within one run); "
        f"Python {platform.python_version()}, "
        f"mujoco {mujoco.__version__}, pybullet {pybullet.getAPIVersion()}, "
        f"gymnasium {gym.__version__}, bipedbench {bipedbench.__version__}"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=20_000, help="env steps per round")
    parser.add_argument("--rounds", type=int, default=3, help="alternating rounds")
    parser.add_argument("--write", action="store_true", help="update benchmarks/RESULTS.md")
    args = parser.parse_args()

    actions = np.random.default_rng(0).uniform(-1, 1, (args.steps, 6)).astype(np.float32)
    candidates: dict[str, Callable[[], float]] = {
        "gymnasium Walker2d-v5": lambda: time_env("Walker2d-v5", actions)
    }
    for robot in ROBOTS.names():
        for backend, raw in (("mujoco", time_raw_mujoco), ("pybullet", time_raw_pybullet)):
            for version in sorted(ROBOTS.get(robot).versions):
                eid = bipedbench.env_id(robot, backend, version)
                candidates[eid] = lambda eid=eid: time_env(eid, actions)
            # the simulator alone, stepping the v0 model one physics step per call
            candidates[f"raw {backend} {robot}"] = lambda raw=raw, robot=robot: raw(robot, actions)
    rates: dict[str, list[float]] = {name: [] for name in candidates}
    for _ in range(args.rounds):
        for name, fn in candidates.items():
            rates[name].append(fn())
    median = {name: statistics.median(r) for name, r in rates.items()}

    gym_rate = median["gymnasium Walker2d-v5"]
    rows = [
        "| env | steps/s (median) | rounds | vs gymnasium Walker2d-v5 | vs raw simulator |",
        "|---|---:|---:|---:|---:|",
    ]
    for name, rate in median.items():
        vs_raw = ""
        if name.startswith("bipedbench/"):
            robot_env, backend, _ = name.removeprefix("bipedbench/").rsplit("-", 2)
            robot = next(r for r in ROBOTS.names() if ROBOTS.get(r).env_name == robot_env)
            vs_raw = f"{rate / median[f'raw {backend} {robot}']:.2f}×"
        rounds = ", ".join(f"{r:,.0f}" for r in rates[name])
        rows.append(f"| {name} | {rate:,.0f} | {rounds} | {rate / gym_rate:.2f}× | {vs_raw} |")
    table = "\n".join(rows)
    report = (
        f"{START}\n## Env throughput\n\n"
        "Command: `python -m benchmarks.perf.env_throughput "
        f"--steps {args.steps} --rounds {args.rounds} --write`\n\n"
        f"Machine: {machine()}. Measured {time.strftime('%Y-%m-%d')}.\n\n"
        "Random actions, resets included, through `gymnasium.make` (so with its wrappers); "
        "raw = setting the actuators and stepping the simulator only, on the same model.\n\n"
        f"{table}\n{END}"
    )
    print(report)
    if args.write:
        update_results(report, START, END)


if __name__ == "__main__":
    main()
