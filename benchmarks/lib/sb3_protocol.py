"""Stable-Baselines3's TD3 with bipedbench's TD3 defaults and training protocol, for the
benchmarks that compare against it (``train_throughput.py``, ``batched_seeds.py``,
``sb3_gait_reward.py``): batch 100, γ 0.99, lr 1e-3, τ 0.005, policy delay 2, target noise
0.2 clipped at 0.5, 400-300 nets, N(0, 0.1) exploration, ``learning_starts`` random steps,
then as many updates as each episode had steps, at its end."""

from __future__ import annotations

import gymnasium as gym
import numpy as np


def sb3_td3(env: gym.Env, seed: int, learning_starts: int, device: str = "cpu"):
    """SB3's ``TD3`` on ``env`` with bipedbench's protocol (module docstring)."""
    from stable_baselines3 import TD3
    from stable_baselines3.common.noise import NormalActionNoise

    n = env.action_space.shape[0]
    return TD3(
        "MlpPolicy",
        env,
        learning_rate=1e-3,
        buffer_size=1_000_000,
        learning_starts=learning_starts,
        batch_size=100,
        tau=0.005,
        gamma=0.99,
        train_freq=(1, "episode"),
        gradient_steps=-1,
        action_noise=NormalActionNoise(np.zeros(n), 0.1 * np.ones(n)),
        policy_delay=2,
        target_policy_noise=0.2,
        target_noise_clip=0.5,
        policy_kwargs={"net_arch": [400, 300]},
        seed=seed,
        device=device,
        verbose=0,
    )
