"""TD3 (Fujimoto et al. 2018): twin critics, min target, delayed actor on Q1.

The paper's networks: actor MLP 400-300 ReLU → tanh; critics MLP 400-300 on (s, a);
y = r + γ(1 − done)·min(Q1′, Q2′)(s′, ã′) with ã′ = clip(π′(s′) + clip(N(0, 0.2), ±0.5), ±1);
critic loss MSE(Q1, y) + MSE(Q2, y); every ``policy_delay`` updates the actor maximises Q1
and the targets move by τ.
"""

from __future__ import annotations

import copy
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
import torch

from bipedbench.agents.common import (
    Batch,
    MLPActor,
    MLPCritic,
    batch_mean,
    check_hyperparameters,
    frozen,
    load_modules_state,
    make_adam,
    modules_state,
    mse,
    obs_tensor,
    soft_update,
    target_policy_action,
)


@dataclass
class TD3Config:
    """TD3 hyper-parameters; the defaults are the paper's."""

    actor_lr: float = 1e-3
    """Adam learning rate of the actor."""
    critic_lr: float = 1e-3
    """Adam learning rate of the two critics (one optimiser)."""
    gamma: float = 0.99
    """Discount factor γ."""
    tau: float = 0.005
    """Target-network update rate τ."""
    policy_noise: float = 0.2
    """Std of the target policy smoothing noise (actions in [-1, 1])."""
    noise_clip: float = 0.5
    """The smoothing noise is clipped to ±noise_clip."""
    policy_delay: int = 2
    """Actor and target updates happen every ``policy_delay`` critic updates."""
    hidden_sizes: tuple[int, ...] = (400, 300)
    """Hidden layer sizes of the actor and of each critic."""

    def __post_init__(self) -> None:
        check_hyperparameters(self)


def td3_target(
    reward: torch.Tensor,
    not_done: torch.Tensor,
    q1_next: torch.Tensor,
    q2_next: torch.Tensor,
    gamma: float,
) -> torch.Tensor:
    """Clipped double-Q target y = r + γ·(1 − done)·min(Q1′, Q2′)."""
    return reward + gamma * not_done * torch.minimum(q1_next, q2_next)


def td3_critic_loss(q1: torch.Tensor, q2: torch.Tensor, y: torch.Tensor) -> torch.Tensor:
    """MSE(Q1, y) + MSE(Q2, y) (one per seed for seed-stacked inputs)."""
    return mse(q1, y) + mse(q2, y)


def td3_actor_loss(q1_pi: torch.Tensor) -> torch.Tensor:
    """−mean Q1(s, π(s)): the actor maximises the first critic only."""
    return -batch_mean(q1_pi)


class TD3:
    """TD3: twin critics, min target, delayed actor on Q1; 400-300 MLPs."""

    config_class: ClassVar[type] = TD3Config
    seed_batching: ClassVar[bool] = True  # `bipedbench run --seeds`: agents/seed_stack.py

    def __init__(self, obs_dim: int, act_dim: int, config: TD3Config, device: torch.device) -> None:
        self.config = config
        self.device = torch.device(device)
        self.window = 1
        hidden = tuple(config.hidden_sizes)
        self.actor = MLPActor(obs_dim, act_dim, hidden).to(self.device)
        self.q1 = MLPCritic(obs_dim, act_dim, hidden).to(self.device)
        self.q2 = MLPCritic(obs_dim, act_dim, hidden).to(self.device)
        self.actor_target = copy.deepcopy(self.actor).requires_grad_(False)
        self.q1_target = copy.deepcopy(self.q1).requires_grad_(False)
        self.q2_target = copy.deepcopy(self.q2).requires_grad_(False)
        self.actor_opt = make_adam(self.actor.parameters(), config.actor_lr)
        self.critic_params = [*self.q1.parameters(), *self.q2.parameters()]
        self.critic_opt = make_adam(self.critic_params, config.critic_lr)
        self.updates = 0

    @torch.no_grad()
    def act(self, obs_window: np.ndarray) -> np.ndarray:
        obs = obs_tensor(obs_window, self.device)[:, -1]
        return self.actor(obs)[0].cpu().numpy()

    @torch.no_grad()
    def act_batch(self, obs_windows: np.ndarray) -> np.ndarray:
        """Deterministic actions ``(B, act_dim)`` for windows ``(B, T, obs_dim)``."""
        return self.actor(obs_tensor(obs_windows, self.device, batched=True)[:, -1]).cpu().numpy()

    @torch.no_grad()
    def q_estimate(self, obs: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        """The critic value the paper's Q-error uses: Q1 (the actor's critic), ``(B,)``
        for windows ``(B, T, obs_dim)`` (the newest observation of each)."""
        return self.q1(obs[:, -1], action)

    def update(self, batch: Batch) -> dict[str, torch.Tensor]:
        cfg = self.config
        obs, next_obs = batch.obs[..., -1, :], batch.next_obs[..., -1, :]
        with torch.no_grad():
            next_action = target_policy_action(
                self.actor_target, next_obs, batch, cfg.policy_noise, cfg.noise_clip
            )
            y = td3_target(
                batch.reward,
                batch.not_done,
                self.q1_target(next_obs, next_action),
                self.q2_target(next_obs, next_action),
                cfg.gamma,
            )
        q1, q2 = self.q1(obs, batch.action), self.q2(obs, batch.action)
        critic_loss = td3_critic_loss(q1, q2, y)
        self.critic_opt.zero_grad(set_to_none=True)
        critic_loss.sum().backward()  # the sum over seeds, if stacked: each seed's own gradient
        self.critic_opt.step()
        metrics = {"critic_loss": critic_loss.detach(), "q_mean": batch_mean(q1.detach())}

        self.updates += 1
        if self.updates % cfg.policy_delay == 0:
            with frozen(self.critic_params):
                actor_loss = td3_actor_loss(self.q1(obs, self.actor(obs)))
                self.actor_opt.zero_grad(set_to_none=True)
                actor_loss.sum().backward()
            self.actor_opt.step()
            soft_update(self.actor_target, self.actor, cfg.tau)
            soft_update(self.q1_target, self.q1, cfg.tau)
            soft_update(self.q2_target, self.q2, cfg.tau)
            metrics["actor_loss"] = actor_loss.detach()
        return metrics

    def state_dict(self) -> dict[str, Any]:
        return {**modules_state(self, _MODULES), "updates": self.updates}

    def load_state_dict(self, state: Mapping[str, Any]) -> None:
        load_modules_state(self, state, _MODULES)
        self.updates = int(state["updates"])


_MODULES = (
    "actor",
    "q1",
    "q2",
    "actor_target",
    "q1_target",
    "q2_target",
    "actor_opt",
    "critic_opt",
)
