"""ATD3 (the paper's Adversarial TD3): TD3 with adversarial critics and a mean-Q actor.

The paper's Alg. 1: the target is TD3's, y = r + γ(1 − done)·min(Q1′, Q2′)(s′, ã′);
the critics minimise MSE(Q1, y) + MSE(Q2, y) − β·MSE(Q1, Q2) (β = 0.1), which pushes the two
estimates to opposite sides of y; the delayed actor maximises (Q1 + Q2)/2.
Networks are TD3's 400-300 MLPs.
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
from bipedbench.agents.td3 import td3_target


@dataclass
class ATD3Config:
    """ATD3 hyper-parameters; the defaults are the paper's."""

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
    beta: float = 0.1
    """Weight β of the adversarial term −β·MSE(Q1, Q2) (the paper keeps β in [0, 0.5))."""
    hidden_sizes: tuple[int, ...] = (400, 300)
    """Hidden layer sizes of the actor and of each critic."""

    def __post_init__(self) -> None:
        check_hyperparameters(self)


def atd3_critic_loss(
    q1: torch.Tensor, q2: torch.Tensor, y: torch.Tensor, beta: float
) -> torch.Tensor:
    """MSE(Q1, y) + MSE(Q2, y) − β·MSE(Q1, Q2); the last term reaches both critics."""
    return mse(q1, y) + mse(q2, y) - beta * mse(q1, q2)


def atd3_actor_loss(q1_pi: torch.Tensor, q2_pi: torch.Tensor) -> torch.Tensor:
    """−mean (Q1 + Q2)/2 at (s, π(s)): the actor maximises the mean of both critics."""
    return -batch_mean(0.5 * (q1_pi + q2_pi))


class ATD3:
    """ATD3: TD3 with adversarial critics (−β·MSE(Q1, Q2)) and a mean-Q actor; MLPs."""

    config_class: ClassVar[type] = ATD3Config
    seed_batching: ClassVar[bool] = True  # `bipedbench run --seeds`: agents/seed_stack.py

    def __init__(
        self, obs_dim: int, act_dim: int, config: ATD3Config, device: torch.device
    ) -> None:
        if not 0.0 <= config.beta < 0.5:
            # β ≥ 0.5 lets the adversarial term dominate: the critics diverge (paper §III-B).
            raise ValueError(f"beta must be in [0, 0.5), got {config.beta}")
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
        """The critic value the paper's Q-error uses: (Q1 + Q2)/2, ``(B,)`` for windows
        ``(B, T, obs_dim)`` (the newest observation of each)."""
        last = obs[:, -1]
        return 0.5 * (self.q1(last, action) + self.q2(last, action))

    def update(self, batch: Batch) -> dict[str, torch.Tensor]:
        # MLPs see the newest observation of each window.
        return atd3_update(self, batch, batch.obs[..., -1, :], batch.next_obs[..., -1, :])

    def state_dict(self) -> dict[str, Any]:
        return {**modules_state(self, _MODULES), "updates": self.updates}

    def load_state_dict(self, state: Mapping[str, Any]) -> None:
        load_modules_state(self, state, _MODULES)
        self.updates = int(state["updates"])


def atd3_update(
    agent: Any, batch: Batch, obs: torch.Tensor, next_obs: torch.Tensor
) -> dict[str, torch.Tensor]:
    """One ATD3 update of ``agent``'s networks, fed ``obs``/``next_obs`` as they expect them
    (the newest observation for MLPs, whole windows for ATD3_RNN's GRUs).

    Critics: adversarial loss on the clipped double-Q target; every ``policy_delay`` updates
    the actor ascends the mean of both critics and the targets follow softly.
    """
    cfg = agent.config
    with torch.no_grad():
        next_action = target_policy_action(
            agent.actor_target, next_obs, batch, cfg.policy_noise, cfg.noise_clip
        )
        y = td3_target(
            batch.reward,
            batch.not_done,
            agent.q1_target(next_obs, next_action),
            agent.q2_target(next_obs, next_action),
            cfg.gamma,
        )
    q1, q2 = agent.q1(obs, batch.action), agent.q2(obs, batch.action)
    critic_loss = atd3_critic_loss(q1, q2, y, cfg.beta)
    agent.critic_opt.zero_grad(set_to_none=True)
    critic_loss.sum().backward()  # the sum over seeds, if stacked: each seed's own gradient
    agent.critic_opt.step()
    metrics = {
        "critic_loss": critic_loss.detach(),
        "q_mean": batch_mean((0.5 * (q1 + q2)).detach()),
        "q_gap": batch_mean((q1 - q2).detach().abs()),
    }

    agent.updates += 1
    if agent.updates % cfg.policy_delay == 0:
        with frozen(agent.critic_params):
            pi = agent.actor(obs)
            actor_loss = atd3_actor_loss(agent.q1(obs, pi), agent.q2(obs, pi))
            agent.actor_opt.zero_grad(set_to_none=True)
            actor_loss.sum().backward()
        agent.actor_opt.step()
        soft_update(agent.actor_target, agent.actor, cfg.tau)
        soft_update(agent.q1_target, agent.q1, cfg.tau)
        soft_update(agent.q2_target, agent.q2, cfg.tau)
        metrics["actor_loss"] = actor_loss.detach()
    return metrics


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
