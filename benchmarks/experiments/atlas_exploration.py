"""How long the boom Atlas stands under exploration noise: the reset pose held as constant
position targets (``bipedbench rollout --policy hold``) plus N(0, σ) on every action entry at
every 4 ms step, as TD3's exploration adds it, optionally with the targets rate-limited to
``--vmax`` rad/s (how Webots' position motors move towards a new target, the paper's
simulator). Episode lengths say what a learner's noisy episodes look like::

    python -m benchmarks.experiments.atlas_exploration --write
"""

from __future__ import annotations

import argparse

import gymnasium as gym
import numpy as np

import bipedbench
from bipedbench.rollouts.rollout import make_policy

START = "<!-- atlas_exploration:start -->"
END = "<!-- atlas_exploration:end -->"


def episode(
    backend: str, sigma: float, seed: int, vmax: float | None, version: str = "v0"
) -> tuple[int, float]:
    """(length, return) of one held-pose episode under noise σ, targets limited to vmax."""
    env = gym.make(bipedbench.env_id("atlas", backend, version))
    try:
        base = env.unwrapped
        lo, hi = np.array(base.robot.joint_ranges()).T
        step = None if vmax is None else vmax * base.dt / (0.5 * (hi - lo))
        rng = np.random.default_rng(seed)
        hold = make_policy("hold")
        hold.reset()
        obs, _ = env.reset(seed=seed)
        command = hold(obs).copy()
        length, total, done = 0, 0.0, False
        while not done:
            want = np.clip(hold(obs) + rng.normal(0.0, sigma, 6), -1.0, 1.0)
            command = want if step is None else command + np.clip(want - command, -step, step)
            obs, reward, terminated, truncated, _ = env.step(command)
            length, total, done = length + 1, total + float(reward), terminated or truncated
        return length, total
    finally:
        env.close()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seeds", type=int, default=5)
    parser.add_argument("--sigmas", type=float, nargs="+", default=[0.0, 0.05, 0.1, 0.2])
    parser.add_argument("--vmax", type=float, nargs="*", default=[5.0],
                        help="Rate limits to try besides none, rad/s.")  # fmt: skip
    parser.add_argument("--version", default="v0", help="Atlas env version (v1: the servos).")
    parser.add_argument("--write", action="store_true", help="Update benchmarks/results/.")
    args = parser.parse_args()
    start, end = (START, END) if args.version == "v0" else (
        START.replace(":start", f"_{args.version}:start"),
        END.replace(":end", f"_{args.version}:end"))  # fmt: skip
    lines = ["| simulator | targets | σ | episode length, mean (seeds) | return, mean |",
             "|---|---|---:|---|---:|"]  # fmt: skip
    for backend in ("mujoco", "pybullet"):
        for vmax in [None, *args.vmax]:
            for sigma in args.sigmas:
                if vmax is not None and sigma == 0.0:
                    continue
                runs = [episode(backend, sigma, s, vmax, args.version) for s in range(args.seeds)]
                lengths = [n for n, _ in runs]
                how = "as given" if vmax is None else f"≤ {vmax:g} rad/s"
                lines.append(
                    f"| {backend} | {how} | {sigma:g} | {np.mean(lengths):.0f} "
                    f"({', '.join(map(str, lengths))}) | {np.mean([r for _, r in runs]):.0f} |"
                )
                print(lines[-1], flush=True)
    table = "\n".join(lines)
    if args.write:
        from benchmarks.lib.results_file import update_results

        vmax = " ".join(f"{v:g}" for v in args.vmax)
        sigmas = " ".join(f"{s:g}" for s in args.sigmas)
        section = (
            f"{start}\n## Atlas under exploration noise: how long the held reset pose stands"
            f"{'' if args.version == 'v0' else f' (Atlas-{args.version})'}\n\n"
            f"Command: `python -m benchmarks.experiments.atlas_exploration --seeds {args.seeds} "
            f"--sigmas {sigmas} --vmax {vmax} --version {args.version} --write`. "
            f"Atlas-*-{args.version}, the reset pose held as "
            "constant targets plus N(0, σ) on every action entry (normalised, as TD3's "
            f"exploration adds it; the paper's Atlas σ is 0.2), 1000 steps of 4 ms at most; "
            "'targets ≤ v rad/s': the commanded targets move "
            "towards the noisy ones at most that fast (a position motor with a speed limit, "
            f"as Webots' are).\n\n{table}\n{end}"
        )
        print(f"wrote {update_results(section, start, end)}")


if __name__ == "__main__":
    main()
