"""The paper's reward in another library: Stable-Baselines3 TD3 on ``GaitReward(env, "paper")``.

Trains SB3's TD3 with bipedbench's TD3 protocol (the paper's: batch 100, γ 0.99, lr 1e-3,
τ 0.005, policy delay 2, target noise 0.2 clipped at 0.5, 400-300 nets, 10,000 random steps,
N(0, 0.1) exploration, as many updates as each episode had steps, at its end) on
``bipedbench.envs.wrappers.GaitReward`` — the paper's gait reward as a Gymnasium wrapper, its
end-of-gait corrections paid on the step where the gait ends — and evaluates it every 5,000
steps like a bipedbench run: 10 deterministic episodes of the env's own reward (r^d) with the
suite's evaluation seeds, and each episode's ``walks`` verdict. ``evaluations.csv`` has the
columns of a run's, so ``bipedbench report`` draws it beside one::

    pip install -e '.[bench]'
    python -m benchmarks.experiments.sb3_gait_reward --steps 300000 --version v1 \
        --out runs/sb3-td3-gait-s0

Compare with bipedbench's own trainer on the same env, reward and budget::

    bipedbench run --backend pybullet --agent td3 --reward paper --env-version v1 \\
        --steps 300000 --out runs/td3-gait-s0

It does not resume: a killed run starts again.
"""

from __future__ import annotations

import argparse
import csv
import json
import time
from pathlib import Path

import gymnasium as gym
import numpy as np
import torch

import bipedbench
from benchmarks.lib.sb3_protocol import sb3_td3
from bipedbench.envs.wrappers import GaitReward
from bipedbench.training.evaluation import evaluate


class SB3Policy:
    """An SB3 model as the ``act(window)`` agent that bipedbench's evaluation runs."""

    window = 1

    def __init__(self, model) -> None:
        self.model = model

    def act(self, window: np.ndarray) -> np.ndarray:
        return self.model.predict(np.asarray(window)[-1], deterministic=True)[0]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--steps", type=int, default=300_000)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--reward", default="paper", help="Training reward spec of the wrapper.")
    parser.add_argument("--version", default="v2", help="Walker2d-pybullet env version.")
    parser.add_argument("--start-steps", type=int, default=10_000)
    parser.add_argument("--eval-every", type=int, default=5_000)
    parser.add_argument("--eval-episodes", type=int, default=10)
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--out", type=Path, required=True, help="New output directory.")
    args = parser.parse_args()
    from stable_baselines3.common.callbacks import BaseCallback

    torch.set_num_threads(args.threads)
    args.out.mkdir(parents=True, exist_ok=False)
    env_id = bipedbench.env_id("walker2d", "pybullet", args.version)
    env = GaitReward(gym.make(env_id), spec=args.reward)
    env.reset(seed=args.seed)
    eval_env = gym.make(env_id)
    model = sb3_td3(env, args.seed, args.start_steps)
    config = {**vars(args), "out": str(args.out), "env_id": env_id, "library": "sb3"}
    (args.out / "config.json").write_text(json.dumps(config, indent=2) + "\n")
    log = (args.out / "evaluations.csv").open("w", newline="")
    writer = csv.writer(log)
    writer.writerow(["step", "mean_return", "std_return", "mean_length", "walks", "wall_s"])
    start = time.perf_counter()
    best = {"best_return": -np.inf}

    class Evaluate(BaseCallback):
        def _on_step(self) -> bool:
            step = self.num_timesteps
            if step % args.eval_every == 0 or step == args.steps:
                result = evaluate(SB3Policy(model), eval_env, args.eval_episodes, args.seed)
                row = [step, result.mean_return, result.std_return, result.mean_length]
                writer.writerow([*row, result.walks_fraction, round(time.perf_counter() - start)])
                log.flush()
                if result.mean_return > best["best_return"]:
                    best.update(best_return=result.mean_return, best_step=step,
                                best_walks=result.walks_fraction)  # fmt: skip
                print(
                    f"step {step}: {row[1]:.1f} ± {row[2]:.1f}, {result.walks_text()}", flush=True
                )
            return True

    model.learn(total_timesteps=args.steps, callback=Evaluate())
    log.close()
    summary = {"steps": args.steps, **best, "wall_time": time.perf_counter() - start}
    (args.out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")


if __name__ == "__main__":
    main()
