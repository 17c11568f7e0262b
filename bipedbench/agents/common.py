"""Pieces the built-in agents share: the agent interface, the batch type, MLP networks.

Everything here is used by more than one algorithm file; an algorithm's own logic (its
losses and update) stays in its file.
"""

from __future__ import annotations

import contextlib
import dataclasses
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, ClassVar, Protocol, runtime_checkable

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn
from torch.optim import optimizer as torch_optimizer


@dataclass
class Batch:
    """A minibatch of transitions on the agent's device.

    Seed-stacked updates (:mod:`bipedbench.agents.seed_stack`) give every field a leading
    seed dimension ``N``; agents index from the end (``obs[..., -1, :]``) and reduce over the
    batch with :func:`batch_mean` / :func:`mse`, so one update serves both.

    Attributes:
        obs: ``(B, T, obs_dim)`` windows of observations ending at s (T = the agent's window).
        action: ``(B, act_dim)`` actions in [-1, 1].
        reward: ``(B,)`` training rewards.
        next_obs: ``(B, T, obs_dim)`` windows ending at s'.
        not_done: ``(B,)`` 0 where s' is terminal, 1 otherwise (a time limit is not terminal).
    """

    obs: torch.Tensor
    action: torch.Tensor
    reward: torch.Tensor
    next_obs: torch.Tensor
    not_done: torch.Tensor
    smoothing_noise: torch.Tensor | None = None
    """Standard normal draws shaped like ``action`` for TD3's target policy smoothing, or
    ``None``: drawn inside the update from torch's global generator. Seed-stacked updates
    (:mod:`bipedbench.agents.seed_stack`) pass them in, each seed's from its own generator."""


@runtime_checkable
class Agent(Protocol):
    """What the training loop needs from an agent.

    An agent class is registered by name; the loop builds it as
    ``cls(obs_dim, act_dim, config, device)`` with ``config`` an instance of
    ``cls.config_class`` (a dataclass). Actions are always in [-1, 1]; the loop scales them
    to the environment's bounds.
    """

    config_class: ClassVar[type]
    config: Any
    window: int
    """Length T of the observation window the agent acts on (1 for an MLP agent)."""

    def act(self, obs_window: np.ndarray) -> np.ndarray:
        """Deterministic action ``(act_dim,)`` for one ``(T, obs_dim)`` observation window."""
        ...

    def update(self, batch: Batch) -> Mapping[str, torch.Tensor]:
        """One gradient update; returns detached 0-d metric tensors (no host sync)."""
        ...

    def state_dict(self) -> dict[str, Any]:
        """Everything needed to resume: tensors, numbers, strings, nested dicts/lists."""
        ...

    # Optional: ``q_estimate(obs (B, T, obs_dim), action (B, act_dim)) -> (B,)``, the critic
    # value that ``bipedbench run --q-error`` compares with the true discounted return, and
    # ``act_batch(obs_windows (B, T, obs_dim)) -> (B, act_dim)``, ``act`` for B windows in one
    # call (the true-Q rollouts then run side by side; without it, one ``act`` per window).

    def load_state_dict(self, state: Mapping[str, Any]) -> None:
        """Restores what :meth:`state_dict` returned."""
        ...


def policy_batch(agent: Agent) -> Callable[[np.ndarray], np.ndarray]:
    """``agent.act_batch``, or one ``act`` per window for an agent without it."""
    batch = getattr(agent, "act_batch", None)
    if batch is not None:
        return batch
    return lambda windows: np.stack([agent.act(w) for w in windows])


def check_hyperparameters(config: Any) -> None:
    """Raises ``ValueError`` naming the field (and its ``bipedbench run`` flag) for a value
    outside its domain, by the built-in agents' field names: ``*_lr`` > 0, ``gamma`` in
    [0, 1), ``tau`` in (0, 1], ``policy_noise``/``noise_clip`` ≥ 0, ``beta`` in [0, 0.5),
    and every size or count (``policy_delay``, ``window``, ``hidden_sizes``, ``*_gru``,
    ``*_hidden``, ``*_action``) ≥ 1."""

    def fail(name: str, rule: str, value: Any) -> None:
        flag = "--" + name.replace("_", "-")
        raise ValueError(f"{type(config).__name__}.{name} ({flag}) must be {rule}, got {value}")

    for f in dataclasses.fields(config):
        name, value = f.name, getattr(config, f.name)
        if name.endswith("_lr") and not value > 0:
            fail(name, "> 0", value)
        elif name == "gamma" and not 0 <= value < 1:
            fail(name, "in [0, 1)", value)
        elif name == "tau" and not 0 < value <= 1:
            fail(name, "in (0, 1]", value)
        elif name in ("policy_noise", "noise_clip") and not value >= 0:
            fail(name, "≥ 0", value)
        elif name == "beta" and not 0 <= value < 0.5:
            fail(name, "in [0, 0.5)", value)
        elif name == "hidden_sizes" and (not value or any(v < 1 for v in value)):
            fail(name, "one or more sizes ≥ 1", ",".join(map(str, value)))
        elif (
            name in ("policy_delay", "window") or name.endswith(("_gru", "_hidden", "_action"))
        ) and not value >= 1:
            fail(name, "≥ 1", value)


def mlp(sizes: Sequence[int], out_act: nn.Module | None = None) -> nn.Sequential:
    """Linear layers of the given sizes with ReLU between them (and ``out_act`` after).

    The ReLUs work in place on the Linear outputs (nothing else reads them): one activation
    buffer fewer per layer: 1.01× (TD3) to 1.04× (ATD3_RNN) faster updates on a CPU
    (RESULTS.md).
    """
    layers: list[nn.Module] = []
    for i in range(len(sizes) - 1):
        layers.append(nn.Linear(sizes[i], sizes[i + 1]))
        if i < len(sizes) - 2:
            layers.append(nn.ReLU(inplace=True))
    if out_act is not None:
        layers.append(out_act)
    return nn.Sequential(*layers)


class MLPActor(nn.Module):
    """π(s): MLP with ReLU hidden layers and a tanh output (TD3's 400-300 actor)."""

    def __init__(self, obs_dim: int, act_dim: int, hidden: Sequence[int]) -> None:
        super().__init__()
        self.net = mlp([obs_dim, *hidden, act_dim], nn.Tanh())

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        return self.net(obs)


class MLPCritic(nn.Module):
    """Q(s, a): MLP on the concatenation of s and a (TD3's 400-300 critic)."""

    def __init__(self, obs_dim: int, act_dim: int, hidden: Sequence[int]) -> None:
        super().__init__()
        self.net = mlp([obs_dim + act_dim, *hidden, 1])

    def forward(self, obs: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        return self.net(torch.cat([obs, action], dim=-1)).squeeze(-1)


def _unhooked(step: Any) -> Any:
    """``step`` without the hook-and-profiler layer torch's ``Optimizer`` adds to it."""
    return step.__wrapped__ if getattr(step, "hooked", False) else step


_ADAM_STEP = _unhooked(torch.optim.Adam.step)


class LeanFusedAdam(torch.optim.Adam):
    """``torch.optim.Adam(fused=True)`` with the per-step Python work cut to one kernel call.

    Every ``Adam.step`` call runs a hook-and-profiler layer, re-groups the tensors by device
    and dtype and increments each parameter's step counter separately. With one parameter
    group none of this is needed: after the first step (the stock one, which creates the
    state) :meth:`step` increments one tensor holding every step counter (the state's
    ``step`` entries are views of it) and calls the same fused kernel on cached lists. That
    made TD3 and ATD3 updates 1.07× faster on a CPU (RESULTS.md). The state and ``state_dict`` are
    Adam's, so checkpoints are interchangeable. Whenever the fast path does not apply (a
    closure, a missing gradient, several groups, step hooks, an active profiler) the stock
    step runs, with its hooks and profiler range.
    """

    def __init__(self, params: Iterable[nn.Parameter], lr: float) -> None:
        super().__init__(params, lr=lr, fused=True)
        self._cached: tuple[list[torch.Tensor], ...] | None = None
        self._steps: torch.Tensor | None = None  # every parameter's step counter

    def load_state_dict(self, state_dict: dict[str, Any]) -> None:
        super().load_state_dict(state_dict)
        self._cached = self._steps = None  # the state tensors were replaced

    def __setstate__(self, state: dict[str, Any]) -> None:  # copy.deepcopy, pickle
        super().__setstate__(state)
        self._cached = self._steps = None

    def zero_grad(self, set_to_none: bool = True) -> None:
        if not set_to_none:
            super().zero_grad(set_to_none=False)
            return
        for group in self.param_groups:
            for p in group["params"]:
                p.grad = None

    def step(self, closure: Any = None) -> Any:  # type: ignore[override]
        if closure is None and self._cached is not None and self._plain() and not self._observed():
            grads = [p.grad for p in self.param_groups[0]["params"]]
            if all(g is not None for g in grads):
                self._fused_step(grads)  # type: ignore[arg-type]
                return None
        return self._stock_step(closure)

    # torch wraps each optimiser class's ``step`` in its hook-and-profiler layer unless the
    # method is marked as wrapped; the fast path skips the layer, the stock path keeps it.
    step.hooked = True  # type: ignore[attr-defined]

    def _plain(self) -> bool:
        """One parameter group with options the direct kernel call passes on."""
        if len(self.param_groups) != 1:
            return False
        group = self.param_groups[0]
        return not (group["amsgrad"] or group.get("decoupled_weight_decay", False))

    def _observed(self) -> bool:
        """Whether step hooks or a profiler expect to see this step (the stock path)."""
        return bool(
            self._optimizer_step_pre_hooks
            or self._optimizer_step_post_hooks
            or torch_optimizer._global_optimizer_pre_hooks
            or torch_optimizer._global_optimizer_post_hooks
            or torch._C._autograd._profiler_enabled()
        )

    @torch.optim.Optimizer.profile_hook_step
    def _stock_step(self, closure: Any = None) -> Any:
        """Adam's own step; afterwards the fast path's lists are cached where it applies."""
        out = _ADAM_STEP(self, closure)
        params = self.param_groups[0]["params"]
        if self._plain() and all(p in self.state for p in params):
            states = [self.state[p] for p in params]
            self._steps = torch.stack([s["step"] for s in states])
            for s, view in zip(states, self._steps.unbind(), strict=True):
                s["step"] = view  # one add_ on ``self._steps`` increments them all
            self._cached = tuple(
                [s[key] for s in states] for key in ("exp_avg", "exp_avg_sq", "step")
            )
        else:
            self._cached = self._steps = None
        return out

    @torch.no_grad()
    def _fused_step(self, grads: list[torch.Tensor]) -> None:
        assert self._cached is not None and self._steps is not None
        group = self.param_groups[0]
        exp_avgs, exp_avg_sqs, steps = self._cached
        self._steps.add_(1)
        beta1, beta2 = group["betas"]
        torch._fused_adam_(
            group["params"],
            grads,
            exp_avgs,
            exp_avg_sqs,
            [],
            steps,
            amsgrad=False,
            lr=group["lr"],
            beta1=beta1,
            beta2=beta2,
            weight_decay=group["weight_decay"],
            eps=group["eps"],
            maximize=group["maximize"],
            grad_scale=None,
            found_inf=None,
        )


def make_adam(params: Iterable[nn.Parameter], lr: float) -> torch.optim.Adam:
    """Adam with the fused kernel (:class:`LeanFusedAdam`) where torch offers it."""
    params = list(params)
    try:
        return LeanFusedAdam(params, lr)
    except (RuntimeError, ValueError):  # fused unsupported for this device/dtype
        return torch.optim.Adam(params, lr=lr)


@contextlib.contextmanager
def frozen(params: Sequence[nn.Parameter]) -> Iterator[None]:
    """Autograd records no weight gradients for ``params`` inside the block.

    The actor step backpropagates through the critics only to reach the action; the critics'
    own weight gradients would be discarded (the next critic step zeroes them), so not
    computing them skips a third of the critics' backward matmuls (GRU critics: their whole
    observation branch, which does not depend on the action) with identical actor gradients.
    """
    for p in params:
        p.requires_grad_(False)
    try:
        yield
    finally:
        for p in params:
            p.requires_grad_(True)


@torch.no_grad()
def soft_update(target: nn.Module, source: nn.Module, tau: float) -> None:
    """θ′ ← τ·θ + (1 − τ)·θ′ for every parameter, in one fused call.

    Seed-stacked networks carry their :class:`~bipedbench.agents.seed_stack.SeedStack`
    (``target.seed_stack``), which leaves the seeds that sit out this update unchanged.
    """
    stack = getattr(target, "seed_stack", None)
    if stack is not None:
        stack.soft_update(target, source, tau)
        return
    torch._foreach_lerp_(list(target.parameters()), list(source.parameters()), tau)


def target_policy_action(
    actor_target: nn.Module,
    next_obs: torch.Tensor,
    batch: Batch,
    policy_noise: float,
    noise_clip: float,
) -> torch.Tensor:
    """TD3's target policy smoothing: π′(s′) + clip(N(0, σ), −c, c), clipped to [−1, 1]."""
    unit = batch.smoothing_noise
    if unit is None:
        unit = torch.randn_like(batch.action)
    noise = (unit * policy_noise).clamp(-noise_clip, noise_clip)
    return (actor_target(next_obs) + noise).clamp(-1.0, 1.0)


def batch_mean(x: torch.Tensor) -> torch.Tensor:
    """Mean over the batch (last) dimension: a scalar, or one per seed for ``(N, B)``."""
    return x.mean() if x.dim() == 1 else x.mean(-1)


def mse(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """Mean squared error over the batch (last) dimension, like :func:`batch_mean`."""
    if a.dim() == 1:
        return F.mse_loss(a, b)
    return F.mse_loss(a, b, reduction="none").mean(-1)


def linear(x: torch.Tensor, weight: torch.Tensor, bias: torch.Tensor) -> torch.Tensor:
    """``F.linear``, also for seed-stacked weights ``(N, in, out)`` (stored transposed) and
    biases ``(N, 1, out)`` on inputs ``(N, ..., in)``: one batched matmul for all seeds."""
    if weight.dim() == 2:
        return F.linear(x, weight, bias)
    n, inp, out = weight.shape
    y = torch.baddbmm(bias, x.reshape(n, -1, inp), weight)
    return y.view(*x.shape[:-1], out)


def obs_tensor(obs_window: np.ndarray, device: torch.device, batched: bool = False) -> torch.Tensor:
    """One ``(T, obs_dim)`` window as a ``(1, T, obs_dim)`` float32 tensor on ``device``
    (``batched``: windows ``(B, T, obs_dim)`` as they are)."""
    x = torch.as_tensor(np.asarray(obs_window, np.float32), device=device)
    return x if batched else x.unsqueeze(0)


def modules_state(owner: object, names: Sequence[str]) -> dict[str, Any]:
    """``{name: owner.<name>.state_dict()}`` for networks and optimisers."""
    return {name: getattr(owner, name).state_dict() for name in names}


def load_modules_state(owner: object, state: Mapping[str, Any], names: Sequence[str]) -> None:
    """Inverse of :func:`modules_state`; a missing entry raises ``KeyError`` naming it."""
    for name in names:
        if name not in state:
            raise KeyError(f"agent state has no entry {name!r}")
        getattr(owner, name).load_state_dict(state[name])
