"""ATD3_RNN (the paper's main agent): ATD3's losses with GRU networks on observation windows.

The paper's network: the input is the window of the last T = 2 observations (at an episode start the
window is filled with copies of the first observation; windows never cross episodes — the
replay buffer builds them). Every window is read from a zero hidden state.

- actor:  GRU(obs → 400) → last output → Linear 300, ReLU → Linear act_dim → tanh
- critic: [GRU(obs → 300) last output ‖ ReLU(Linear(act → 100))] → Linear 400 → 300, ReLU
  → Linear 1

Losses (from :mod:`bipedbench.agents.atd3`): y = r + γ(1 − done)·min(Q1′, Q2′)(s′, ã′);
MSE(Q1, y) + MSE(Q2, y) − β·MSE(Q1, Q2); the delayed actor maximises (Q1 + Q2)/2.
"""

from __future__ import annotations

import copy
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
import torch
from torch import nn

from bipedbench.agents.atd3 import atd3_update
from bipedbench.agents.common import (
    Batch,
    check_hyperparameters,
    linear,
    load_modules_state,
    make_adam,
    modules_state,
    obs_tensor,
)


@dataclass
class ATD3RNNConfig:
    """ATD3_RNN hyper-parameters; the defaults are the paper's."""

    window: int = 2
    """Length T of the observation window (the paper found T = 2 most reliable)."""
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
    actor_gru: int = 400
    """Hidden size of the actor's GRU."""
    actor_hidden: int = 300
    """Size of the actor's dense layer after the GRU."""
    critic_gru: int = 300
    """Hidden size of each critic's GRU."""
    critic_action: int = 100
    """Size of each critic's action embedding ReLU(Linear(act → critic_action))."""
    critic_hidden: int = 300
    """Size of each critic's dense layer after the concatenation."""

    def __post_init__(self) -> None:
        check_hyperparameters(self)


def gru_last(gru: nn.GRU, obs: torch.Tensor) -> torch.Tensor:
    """Last output of single-layer ``gru`` over ``(B, T, D)`` windows, from a zero hidden state.

    Same maths as ``gru(obs)[0][:, -1]`` (PyTorch's gate equations and parameters), unrolled:
    the first step skips the hidden-state matmul because h0 = 0, and each step projects its
    own input. (One ``(B, T, 3H)`` projection sliced per step is slower on a CPU: autograd
    turns each slice's gradient into a zero-filled ``(B, T, 3H)`` buffer and adds them up.)
    """
    steps = obs.unbind(-2)
    b_hr, b_hz, b_hn = gru.bias_hh_l0.chunk(3, dim=-1)
    i_r, i_z, i_n = linear(steps[0], gru.weight_ih_l0, gru.bias_ih_l0).chunk(3, dim=-1)
    r, z = torch.sigmoid(i_r + b_hr), torch.sigmoid(i_z + b_hz)
    h = (1.0 - z) * torch.tanh(i_n + r * b_hn)
    for x in steps[1:]:
        i_r, i_z, i_n = linear(x, gru.weight_ih_l0, gru.bias_ih_l0).chunk(3, dim=-1)
        h_r, h_z, h_n = linear(h, gru.weight_hh_l0, gru.bias_hh_l0).chunk(3, dim=-1)
        r, z = torch.sigmoid(i_r + h_r), torch.sigmoid(i_z + h_z)
        h = (1.0 - z) * torch.tanh(i_n + r * h_n) + z * h
    return h


class GRUActor(nn.Module):
    """π(window): GRU → last output → Linear, ReLU → Linear → tanh."""

    def __init__(self, obs_dim: int, act_dim: int, gru: int, hidden: int) -> None:
        super().__init__()
        self.gru = nn.GRU(obs_dim, gru, batch_first=True)  # parameter holder for gru_last
        self.head = nn.Sequential(
            nn.Linear(gru, hidden), nn.ReLU(inplace=True), nn.Linear(hidden, act_dim), nn.Tanh()
        )

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        return self.head(gru_last(self.gru, obs))


class GRUCritic(nn.Module):
    """Q(window, a): [GRU last output ‖ ReLU(Linear(a))] → Linear, ReLU → Linear 1."""

    def __init__(self, obs_dim: int, act_dim: int, gru: int, action: int, hidden: int) -> None:
        super().__init__()
        self.gru = nn.GRU(obs_dim, gru, batch_first=True)
        self.action = nn.Sequential(nn.Linear(act_dim, action), nn.ReLU(inplace=True))
        self.head = nn.Sequential(
            nn.Linear(gru + action, hidden), nn.ReLU(inplace=True), nn.Linear(hidden, 1)
        )

    def forward(self, obs: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        features = torch.cat([gru_last(self.gru, obs), self.action(action)], dim=-1)
        return self.head(features).squeeze(-1)


class ATD3RNN:
    """ATD3_RNN: ATD3 losses with GRU actor and critics on windows of T observations."""

    config_class: ClassVar[type] = ATD3RNNConfig
    seed_batching: ClassVar[bool] = True  # `bipedbench run --seeds`: agents/seed_stack.py

    def __init__(
        self, obs_dim: int, act_dim: int, config: ATD3RNNConfig, device: torch.device
    ) -> None:
        if config.window < 1:
            raise ValueError(f"window must be ≥ 1, got {config.window}")
        if not 0.0 <= config.beta < 0.5:
            raise ValueError(f"beta must be in [0, 0.5), got {config.beta}")
        self.config = config
        self.device = torch.device(device)
        self.window = config.window
        self.actor = GRUActor(obs_dim, act_dim, config.actor_gru, config.actor_hidden)
        self.actor = self.actor.to(self.device)
        critic_sizes = (config.critic_gru, config.critic_action, config.critic_hidden)
        self.q1 = GRUCritic(obs_dim, act_dim, *critic_sizes).to(self.device)
        self.q2 = GRUCritic(obs_dim, act_dim, *critic_sizes).to(self.device)
        self.actor_target = copy.deepcopy(self.actor).requires_grad_(False)
        self.q1_target = copy.deepcopy(self.q1).requires_grad_(False)
        self.q2_target = copy.deepcopy(self.q2).requires_grad_(False)
        self.actor_opt = make_adam(self.actor.parameters(), config.actor_lr)
        self.critic_params = [*self.q1.parameters(), *self.q2.parameters()]
        self.critic_opt = make_adam(self.critic_params, config.critic_lr)
        self.updates = 0

    @torch.no_grad()
    def act(self, obs_window: np.ndarray) -> np.ndarray:
        return self.actor(obs_tensor(obs_window, self.device))[0].cpu().numpy()

    @torch.no_grad()
    def act_batch(self, obs_windows: np.ndarray) -> np.ndarray:
        """Deterministic actions ``(B, act_dim)`` for windows ``(B, T, obs_dim)``."""
        return self.actor(obs_tensor(obs_windows, self.device, batched=True)).cpu().numpy()

    @torch.no_grad()
    def q_estimate(self, obs: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        """The critic value the paper's Q-error uses: (Q1 + Q2)/2 of the windows
        ``(B, T, obs_dim)``, ``(B,)``."""
        return 0.5 * (self.q1(obs, action) + self.q2(obs, action))

    def update(self, batch: Batch) -> dict[str, torch.Tensor]:
        # ATD3's losses, with the GRUs reading whole (B, T, obs_dim) windows.
        return atd3_update(self, batch, batch.obs, batch.next_obs)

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
