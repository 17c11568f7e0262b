"""Seed stacking: N independent copies of one agent, updated by one batched call.

``bipedbench run --seeds 0-4`` trains N seeds in one process. Each seed is built exactly as a
single-seed run builds it (its own ``torch.manual_seed``, networks, optimisers); then
:class:`SeedStack` gathers the N agents into one *stacked* agent of the same class whose
linear layers hold ``(N, out, in)`` weights (:class:`SeedLinear`, one ``baddbmm`` for all
seeds) and whose optimisers are one masked Adam over every seed (:class:`SeedAdam`). The
agent's own ``update`` runs unchanged on batches with a leading seed dimension: its losses
are per seed (:func:`~bipedbench.agents.common.mse`) and summed, so each seed's parameters get
exactly their own seed's gradient.

The per-seed agents stay usable: their parameters become views of the stacked ones, so
acting, evaluating and ``state_dict()`` (via :meth:`SeedStack.seed_state_dict`, which also
writes the optimiser state back) see the current weights; a seed's checkpoint is the same
file a single-seed run writes.

Which seeds an update touches is a mask (:meth:`SeedStack.step`): a masked seed's
parameters, optimiser state and target networks do not move, and it draws no smoothing
noise, so a seed that has fewer updates pending is untouched while the others go on.

An agent opts in with ``seed_batching = True`` when its networks are built from
``nn.Linear``, single-layer ``nn.GRU`` parameter holders (read through
:func:`~bipedbench.agents.common.linear`) and parameter-free modules; its optimisers are
Adam without weight decay; its update indexes observations from the end, reduces with
``batch_mean``/``mse``, calls ``.sum().backward()``, draws smoothing noise through
``target_policy_action`` and moves targets with ``soft_update``; and it counts updates in
an int ``updates`` (policy delay: ``config.policy_delay``). CONTRIBUTING.md has the list.
"""

from __future__ import annotations

import copy
from collections.abc import Sequence
from typing import Any

import torch
from torch import nn

from bipedbench.agents.common import linear


class SeedStackError(ValueError):
    """The agent cannot be seed-stacked (it does not follow the contract above)."""


class SeedLinear(nn.Module):
    """N ``nn.Linear`` layers as one: weight ``(N, in, out)``, bias ``(N, 1, out)``.

    The weight is stored transposed (seed k's ``nn.Linear.weight`` is the view
    ``weight[k].T``) so that ``x @ W`` and its weight gradient ``xᵀ @ ∂y`` need no copies.
    """

    def __init__(self, layers: Sequence[nn.Linear]) -> None:
        super().__init__()
        if any(layer.bias is None for layer in layers):
            raise SeedStackError("seed stacking needs nn.Linear layers with a bias")
        self.weight = nn.Parameter(torch.stack([layer.weight.detach().T for layer in layers]))
        self.bias = nn.Parameter(torch.stack([layer.bias.detach()[None] for layer in layers]))
        self.weight.requires_grad_(layers[0].weight.requires_grad)
        self.bias.requires_grad_(layers[0].bias.requires_grad)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return linear(x, self.weight, self.bias)


class SeedGRU(nn.Module):
    """N single-layer ``nn.GRU`` parameter holders (``gru_last`` reads the parameters);
    weights stored transposed, ``(N, in, 3H)``, as in :class:`SeedLinear`."""

    NAMES = ("weight_ih_l0", "weight_hh_l0", "bias_ih_l0", "bias_hh_l0")

    def __init__(self, grus: Sequence[nn.GRU]) -> None:
        super().__init__()
        g = grus[0]
        if g.num_layers != 1 or g.bidirectional or not g.bias or not g.batch_first:
            raise SeedStackError("seed stacking needs single-layer, batch-first GRUs with biases")
        for name in self.NAMES:
            parts = [getattr(gru, name).detach() for gru in grus]
            parts = [p[None] if name.startswith("bias") else p.T for p in parts]
            param = nn.Parameter(torch.stack(parts))
            param.requires_grad_(getattr(g, name).requires_grad)
            setattr(self, name, param)


def _stack_module(modules: Sequence[nn.Module]) -> nn.Module:
    first = modules[0]
    if type(first) is nn.Linear:
        return SeedLinear(modules)  # type: ignore[arg-type]
    if type(first) is nn.GRU:
        return SeedGRU(modules)  # type: ignore[arg-type]
    if first._parameters or first._buffers:
        raise SeedStackError(
            f"{type(first).__name__} holds its own parameters or buffers; seed stacking knows "
            "nn.Linear and nn.GRU (build networks from those)"
        )
    stacked = copy.copy(first)
    stacked.__dict__ = dict(first.__dict__)
    stacked._parameters, stacked._buffers = {}, {}
    stacked._modules = {
        name: _stack_module([m._modules[name] for m in modules])  # type: ignore[misc]
        for name in first._modules
    }
    return stacked


_CONTIGUOUS = torch.contiguous_format


def _stacked_layout(single: torch.Tensor) -> torch.Tensor:
    """A seed's tensor as its slice of the stack: weights transposed (see SeedLinear)."""
    return single.T if single.dim() == 2 else single


def _single_layout(stacked: torch.Tensor, shape: torch.Size) -> torch.Tensor:
    return stacked.T if len(shape) == 2 else stacked.reshape(shape)


class SeedAdam:
    """Adam over seed-stacked parameters, one step counter per seed, masked seeds untouched.

    A step is one call of torch's fused Adam kernel on the active seeds' slices (views of
    the stacked parameters, gradients and moments), each with its own seed's step counter:
    the arithmetic of a single-seed run's :class:`~bipedbench.agents.common.LeanFusedAdam`.
    """

    def __init__(
        self,
        stack: SeedStack,
        params: list[nn.Parameter],
        singles: Sequence[torch.optim.Optimizer],
        single_params: Sequence[Sequence[nn.Parameter]],
    ) -> None:
        groups = singles[0].param_groups
        if not isinstance(singles[0], torch.optim.Adam):
            raise SeedStackError(f"seed stacking supports Adam, not {type(singles[0]).__name__}")
        if len(groups) != 1:
            raise SeedStackError("seed stacking needs optimisers with one parameter group")
        g = groups[0]
        if g.get("weight_decay", 0) or g.get("amsgrad") or g.get("maximize"):
            raise SeedStackError("seed stacking supports Adam without weight decay/amsgrad")
        self.stack, self.params = stack, params
        self.lr, (self.beta1, self.beta2), self.eps = float(g["lr"]), g["betas"], float(g["eps"])
        self.singles, self.single_params = list(singles), [list(p) for p in single_params]
        self.exp_avg = [torch.zeros_like(p) for p in params]
        self.exp_avg_sq = [torch.zeros_like(p) for p in params]
        self.steps = torch.zeros(stack.n, device=params[0].device)  # float32, as fused Adam's
        for k, opt in enumerate(self.singles):
            self._gather(k, opt)
        # Seed k's slices, fixed for the run (the stacked tensors are only updated in place).
        self._seed = [
            (
                [p[k] for p in params],
                [m[k] for m in self.exp_avg],
                [v[k] for v in self.exp_avg_sq],
                [self.steps[k]] * len(params),
            )
            for k in range(stack.n)
        ]

    def _gather(self, k: int, opt: torch.optim.Optimizer) -> None:
        """Seed ``k``'s Adam state (step, moments) from its own optimiser."""
        state = [opt.state.get(p, {}) for p in self.single_params[k]]
        if not any(state):
            return
        steps = {float(s["step"]) for s in state}
        if len(steps) != 1:
            raise SeedStackError("seed stacking needs one step count for all of an optimiser")
        self.steps[k] = steps.pop()
        for key, stacked in (("exp_avg", self.exp_avg), ("exp_avg_sq", self.exp_avg_sq)):
            for buffer, s in zip(stacked, state, strict=True):
                buffer[k].copy_(_stacked_layout(s[key]).reshape(buffer[k].shape))

    def scatter(self, k: int) -> None:
        """Writes seed ``k``'s Adam state into its own optimiser (for its checkpoint)."""
        opt = self.singles[k]
        opt.state.clear()
        if float(self.steps[k]) == 0:
            return
        fused = bool(opt.param_groups[0].get("fused"))
        step = self.steps[k].detach().clone()
        step = step if fused else step.cpu()
        for p, m, v in zip(self.single_params[k], self.exp_avg, self.exp_avg_sq, strict=True):
            opt.state[p] = {
                "step": step.clone(),
                "exp_avg": _single_layout(m[k], p.shape).clone(memory_format=_CONTIGUOUS),
                "exp_avg_sq": _single_layout(v[k], p.shape).clone(memory_format=_CONTIGUOUS),
            }
        if hasattr(opt, "_cached"):  # LeanFusedAdam: its cached lists point at old state
            opt._cached = opt._steps = None  # type: ignore[attr-defined]

    def zero_grad(self, set_to_none: bool = True) -> None:
        for p in self.params:
            p.grad = None

    @torch.no_grad()
    def step(self) -> None:
        active = self.stack.active_seeds
        self.steps.add_(self.stack.active)
        lists: tuple[list[torch.Tensor], ...] = ([], [], [], [], [])
        for k in active:
            params, exp_avgs, exp_avg_sqs, steps = self._seed[k]
            lists[0].extend(params)
            lists[1].extend(p.grad[k] for p in self.params)  # type: ignore[index]
            lists[2].extend(exp_avgs)
            lists[3].extend(exp_avg_sqs)
            lists[4].extend(steps)
        if not active:
            return
        torch._fused_adam_(
            lists[0],
            lists[1],
            lists[2],
            lists[3],
            [],
            lists[4],
            amsgrad=False,
            lr=self.lr,
            beta1=self.beta1,
            beta2=self.beta2,
            weight_decay=0.0,
            eps=self.eps,
            maximize=False,
            grad_scale=None,
            found_inf=None,
        )


class SeedStack:
    """N agents of one class, stacked for batched updates (see the module docstring).

    Args:
        agents: the per-seed agents, fully built (and restored, when resuming).
    """

    def __init__(self, agents: Sequence[Any]) -> None:
        if not agents:
            raise SeedStackError("seed stacking needs at least one agent")
        cls = type(agents[0])
        if not getattr(cls, "seed_batching", False):
            raise SeedStackError(
                f"agent class {cls.__name__} does not declare seed_batching = True; run its "
                "seeds one by one (bipedbench sweep), or make it stackable (CONTRIBUTING.md)"
            )
        if any(type(a) is not cls for a in agents):
            raise SeedStackError("seed stacking needs agents of one class")
        self.n = len(agents)
        self.seeds = list(agents)
        first = agents[0]
        self.device = torch.device(first.device)
        self.active = torch.ones(self.n, device=self.device)
        self.active_seeds = list(range(self.n))
        self._masks: dict[tuple[bool, ...], torch.Tensor] = {}
        self.version = 0  # batched updates so far (the per-seed views' copies follow it)
        self.delay = int(getattr(first.config, "policy_delay", 1))
        self.updates = [int(a.updates) for a in agents]
        stacked = copy.copy(first)
        stacked.__dict__ = dict(first.__dict__)
        self.modules: dict[str, nn.Module] = {}
        mapping: dict[int, nn.Parameter] = {}  # id(agent 0's parameter) → stacked parameter
        self._views: list[tuple[nn.Parameter, list[nn.Parameter]]] = []
        for name, value in first.__dict__.items():
            if isinstance(value, nn.Module):
                module = _stack_module([getattr(a, name) for a in agents]).to(self.device)
                module.seed_stack = self  # type: ignore[assignment]  # read by soft_update
                self.modules[name] = module
                setattr(stacked, name, module)
                for pname, param in module.named_parameters():
                    singles = [getattr(a, name).get_parameter(pname) for a in agents]
                    mapping[id(singles[0])] = param
                    self._views.append((param, singles))
        self.optimizers: dict[str, SeedAdam] = {}
        for name, value in first.__dict__.items():
            if isinstance(value, torch.optim.Optimizer):
                params0 = value.param_groups[0]["params"]
                try:
                    params = [mapping[id(p)] for p in params0]
                except KeyError:
                    raise SeedStackError(
                        f"optimiser {name} holds parameters of no network"
                    ) from None
                singles = [getattr(a, name) for a in agents]
                # each seed's optimiser lists its parameters in agent 0's order
                single_params = [opt.param_groups[0]["params"] for opt in singles]
                seed_adam = SeedAdam(self, params, singles, single_params)
                self.optimizers[name] = seed_adam
                setattr(stacked, name, seed_adam)
            elif (
                isinstance(value, list | tuple)
                and value
                and all(isinstance(p, nn.Parameter) for p in value)
            ):
                setattr(stacked, name, type(value)(mapping[id(p)] for p in value))
        self.agent = stacked
        # Each seed's parameters become views of the stacked ones (optimised in place).
        for param, singles in self._views:
            for k, single in enumerate(singles):
                single.data = _single_layout(param.data[k], single.shape)

    # --- the update -------------------------------------------------------------------
    def wait(self, k: int) -> int:
        """Iterations seed ``k`` must sit out before its next update so that its delayed
        (actor) updates fall on the stack's: the stacked agent's counter and seed k's own
        must agree modulo ``policy_delay``."""
        return (self.updates[k] - int(self.agent.updates)) % self.delay

    def step(self, active: Sequence[bool], batch: Any) -> dict[str, torch.Tensor]:
        """One batched update of the seeds marked ``active`` (the others do not move);
        ``batch`` has a leading seed dimension. Returns the agent's per-seed metrics."""
        key = tuple(bool(on) for on in active)
        if key not in self._masks:  # device copies of the masks seen so far: no transfer
            self._masks[key] = torch.tensor(key, dtype=torch.float32, device=self.device)
        self.active = self._masks[key]
        self.active_seeds = [k for k, on in enumerate(key) if on]
        self.version += 1
        metrics = self.agent.update(batch)
        for k, on in enumerate(active):
            self.updates[k] += bool(on)
        return metrics

    def skip(self) -> None:
        """An iteration in which every seed waits: only the stacked counter moves."""
        self.agent.updates += 1

    @torch.no_grad()
    def soft_update(self, target: nn.Module, source: nn.Module, tau: float) -> None:
        """θ′ ← θ′ + τ·(θ − θ′) for the active seeds only (one fused call)."""
        targets, sources = list(target.parameters()), list(source.parameters())
        if len(self.active_seeds) < self.n:
            targets = [t[k] for k in self.active_seeds for t in targets]
            sources = [s[k] for k in self.active_seeds for s in sources]
        if targets:
            torch._foreach_lerp_(targets, sources, tau)

    # --- per-seed state ---------------------------------------------------------------
    def seed_state_dict(self, k: int) -> dict[str, Any]:
        """Seed ``k``'s agent state, the same as a single-seed run's (tensors cloned)."""
        for opt in self.optimizers.values():
            opt.scatter(k)
        agent = self.seeds[k]
        agent.updates = self.updates[k]
        return _cloned(agent.state_dict())


def _cloned(value: Any) -> Any:
    """Deep copy of a state dict; tensors cloned (views of the stack would save all seeds)."""
    if isinstance(value, torch.Tensor):
        return value.detach().clone(memory_format=_CONTIGUOUS)
    if isinstance(value, dict):
        return {k: _cloned(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_cloned(v) for v in value]
    return value


__all__ = ["SeedAdam", "SeedGRU", "SeedLinear", "SeedStack", "SeedStackError"]
