"""Learning anchor: Stable-Baselines3 TD3 with rl-baselines3-zoo's Walker2DBulletEnv-v0 settings.

rl-baselines3-zoo publishes TD3 on pybullet_envs' ``Walker2DBulletEnv-v0`` (2213.7 at 1 M
steps, its benchmark table). This script trains SB3's TD3 with the zoo's hyper-parameters
for that env (``hyperparams/td3.yml``: TimeFeatureWrapper, γ 0.98, buffer 200,000, 10,000
learning starts, N(0, 0.1) action noise, train at each episode end with as many gradient
steps as the episode had, lr 1e-3, 400-300 nets; SB3's default batch of 256) on
bipedbench's Roboschool-parity walker, ``bipedbench/Walker2d-pybullet-v2`` (``--version``) with
``joint_ranges="roboschool"``, and evaluates it every 5,000 steps on 10 deterministic
episodes of the env's reward (r^d), writing ``evaluations.csv`` like a bipedbench run::

    pip install -e '.[bench]'
    python -m benchmarks.experiments.zoo_anchor --steps 300000 --version v1 \
        --out runs/zoo-td3-v1rs-s0

Compare with bipedbench's own TD3 on the same env and budget::

    bipedbench run --backend pybullet --agent td3 --env-kwargs joint_ranges=roboschool \\
        --steps 300000 --out runs/anchor-td3-v1rs-s0

It does not resume: a killed run starts again.
"""

from __future__ import annotations

import argparse
import csv
import time
from pathlib import Path

import gymnasium as gym
import numpy as np
import torch

import bipedbench  # noqa: F401  (registers the envs)

ENV_ID = "bipedbench/Walker2d-pybullet-{version}"
ENV_KWARGS = {"joint_ranges": "roboschool"}


def zoo_td3(env: gym.Env, seed: int):
    """SB3 TD3 with the zoo's Walker2DBulletEnv-v0 hyper-parameters."""
    from stable_baselines3 import TD3
    from stable_baselines3.common.noise import NormalActionNoise

    n = env.action_space.shape[0]
    return TD3(
        "MlpPolicy",
        env,
        gamma=0.98,
        buffer_size=200_000,
        learning_starts=10_000,
        action_noise=NormalActionNoise(np.zeros(n), 0.1 * np.ones(n)),
        gradient_steps=-1,
        train_freq=(1, "episode"),
        learning_rate=1e-3,
        policy_kwargs={"net_arch": [400, 300]},
        seed=seed,
        verbose=0,
    )


def make(seed: int, version: str) -> gym.Env:
    from sb3_contrib.common.wrappers import TimeFeatureWrapper

    env = TimeFeatureWrapper(gym.make(ENV_ID.format(version=version), **ENV_KWARGS))
    env.reset(seed=seed)
    return env


def evaluate(model, env: gym.Env, episodes: int, seed: int) -> list[float]:
    returns = []
    for i in range(episodes):
        obs, _ = env.reset(seed=seed + i)
        total, done = 0.0, False
        while not done:
            action, _ = model.predict(obs, deterministic=True)
            obs, reward, term, trunc, _ = env.step(action)
            total += float(reward)
            done = term or trunc
        returns.append(total)
    return returns


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--steps", type=int, default=300_000)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--eval-every", type=int, default=5_000)
    parser.add_argument("--eval-episodes", type=int, default=10)
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument(
        "--version", default="v2", help="Walker2d env version (the RESULTS.md anchor: v1)."
    )
    parser.add_argument("--out", type=Path, required=True, help="New output directory.")
    args = parser.parse_args()
    from stable_baselines3.common.callbacks import BaseCallback

    torch.set_num_threads(args.threads)
    args.out.mkdir(parents=True, exist_ok=False)
    env, eval_env = make(args.seed, args.version), make(args.seed + 10_000, args.version)
    model = zoo_td3(env, args.seed)
    log = (args.out / "evaluations.csv").open("w", newline="")
    writer = csv.writer(log)
    writer.writerow(["step", "mean_return", "std_return", "wall_s"])
    start = time.perf_counter()

    class Evaluate(BaseCallback):
        def _on_step(self) -> bool:
            if self.num_timesteps % args.eval_every == 0:
                returns = evaluate(model, eval_env, args.eval_episodes, 10**6)
                row = [self.num_timesteps, np.mean(returns), np.std(returns)]
                writer.writerow([*row, round(time.perf_counter() - start, 1)])
                log.flush()
                print(f"step {row[0]}: {row[1]:.1f} ± {row[2]:.1f}", flush=True)
            return True

    model.learn(total_timesteps=args.steps, callback=Evaluate())
    log.close()


if __name__ == "__main__":
    main()
