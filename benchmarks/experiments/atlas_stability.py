"""Random-action stability of the Atlas envs: counts ``info["sim_unstable"]``.

Usage: ``python -m benchmarks.experiments.atlas_stability [--episodes 1000]
[--backends mujoco pybullet] [--version v0]``.
Each episode: ``reset(seed=i)``, uniform random actions in [-1, 1] (seeded), until the
episode terminates or is truncated (1000 steps).
"""

from __future__ import annotations

import argparse
import time

import gymnasium as gym
import numpy as np

import bipedbench  # noqa: F401  (registers the envs)


def measure(backend: str, episodes: int, version: str = "v0") -> dict[str, float]:
    env = gym.make(f"bipedbench/Atlas-{backend}-{version}")
    unstable = steps = 0
    max_joint_speed = 0.0
    start = time.perf_counter()
    for i in range(episodes):
        env.reset(seed=i)
        rng = np.random.default_rng(1_000_000 + i)
        done = False
        while not done:
            _, _, terminated, truncated, info = env.step(rng.uniform(-1.0, 1.0, 6))
            steps += 1
            unstable += bool(info["sim_unstable"])
            max_joint_speed = max(
                max_joint_speed, float(np.abs(env.unwrapped.state.joint_vel).max())
            )
            done = terminated or truncated
    env.close()
    return {
        "episodes": episodes,
        "steps": steps,
        "unstable": unstable,
        "max_joint_speed": max_joint_speed,
        "seconds": time.perf_counter() - start,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=1000)
    parser.add_argument("--backends", nargs="+", default=["mujoco", "pybullet"])
    parser.add_argument("--version", default="v0", help="Atlas env version (v0, v1, v2).")
    args = parser.parse_args()
    for backend in args.backends:
        r = measure(backend, args.episodes, args.version)
        print(
            f"Atlas-{backend}-{args.version}: {r['episodes']} episodes, {r['steps']} steps, "
            f"{r['unstable']} unstable, max |q̇| {r['max_joint_speed']:.1f} rad/s, "
            f"{r['seconds']:.0f} s",
            flush=True,
        )


if __name__ == "__main__":
    main()
