"""The agent contract, checked for every agent (built-in or plugin) before it trains.

When an agent class is registered: its ``config_class`` is a dataclass whose every field
has a default of a type the CLI and ``config.json`` can carry. When a run builds the agent:
``window`` is an int ≥ 1, ``act`` returns ``act_dim`` finite numbers, ``state_dict()`` holds
only tensors and JSON values (so checkpoints load with ``torch.load(weights_only=True)``),
and one trial ``update`` on a copy of the agent (a random batch; the run's random streams are
left as they were) returns a mapping of names to 0-d tensors. The first real update is
checked again. Every failure is one :class:`AgentContractError` line naming the agent and
the rule, raised before anything is written or trained.
"""

from __future__ import annotations

import copy
import dataclasses
import types
import typing
from collections.abc import Mapping
from typing import Any

import numpy as np
import torch

from bipedbench.agents.common import Batch

#: Field types a config can have (``with_overrides`` parses them from flags).
SCALARS = (int, float, bool, str)


class AgentContractError(ValueError):
    """An agent does not follow the contract (``bipedbench.agents.common.Agent``)."""


def _fail(name: str, rule: str) -> AgentContractError:
    return AgentContractError(f"agent {name!r} breaks the agent contract: {rule}")


def _supported(tp: Any) -> bool:
    origin = typing.get_origin(tp)
    if tp in SCALARS:
        return True
    if origin in (typing.Union, types.UnionType):
        return all(a is type(None) or _supported(a) for a in typing.get_args(tp))
    if origin in (tuple, list):
        return all(a is Ellipsis or _supported(a) for a in typing.get_args(tp))
    return False


def check_config_class(name: str, cls: type) -> None:
    """Every field of ``cls.config_class`` has a default of a supported type."""
    config_class = getattr(cls, "config_class", None)
    if not dataclasses.is_dataclass(config_class):
        raise _fail(name, "its class needs a dataclass `config_class`")
    try:
        hints = typing.get_type_hints(config_class)
    except Exception as exc:
        raise _fail(name, f"the types of {config_class.__name__} cannot be read ({exc})") from None
    for f in dataclasses.fields(config_class):
        if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
            raise _fail(name, f"config field {f.name!r} needs a default")
        if not _supported(hints.get(f.name)):
            raise _fail(
                name,
                f"config field {f.name!r} has type {hints.get(f.name)}; supported: int, float, "
                "bool, str, tuples/lists of those, and Optional",
            )


def check_state(name: str, state: Any, where: str = "state_dict()") -> None:
    """``state`` holds only tensors, numbers, strings, None, and dicts/lists of those."""

    def walk(value: Any, path: str) -> None:
        if isinstance(value, torch.Tensor) or value is None or isinstance(value, SCALARS):
            return
        if isinstance(value, Mapping):
            for key, item in value.items():
                if not isinstance(key, str | int):
                    raise _fail(name, f"{where} key {key!r} at {path or 'top'} is not a str/int")
                walk(item, f"{path}.{key}" if path else str(key))
            return
        if isinstance(value, list | tuple):
            for i, item in enumerate(value):
                walk(item, f"{path}[{i}]")
            return
        raise _fail(
            name,
            f"{where} holds a {type(value).__module__}.{type(value).__name__} at "
            f"{path or 'top'}; only tensors and JSON values load with weights_only=True "
            "(convert arrays with torch.as_tensor)",
        )

    walk(state, "")


def check_update_result(name: str, metrics: Any) -> None:
    """``update`` returned ``{name: 0-d tensor}`` (detached metrics, no host sync)."""
    if not isinstance(metrics, Mapping):
        raise _fail(name, f"update() must return a dict of 0-d tensors, got {type(metrics)}")
    for key, value in metrics.items():
        if not isinstance(value, torch.Tensor) or value.dim() != 0:
            what = type(value).__name__ if not isinstance(value, torch.Tensor) else value.shape
            raise _fail(name, f"update() metric {key!r} must be a 0-d tensor, got {what}")


def check_agent(name: str, agent: Any, obs_dim: int, act_dim: int) -> None:
    """The run-time part of the contract (see the module docstring)."""
    window = getattr(agent, "window", None)
    if not isinstance(window, int) or window < 1:
        raise _fail(name, f"`window` must be an int ≥ 1, got {window!r}")
    action = np.asarray(agent.act(np.zeros((window, obs_dim), np.float32)))
    if action.shape != (act_dim,) or not np.isfinite(action).all():
        raise _fail(name, f"act() must return {act_dim} finite numbers, got shape {action.shape}")
    if hasattr(agent, "act_batch"):
        windows = np.random.default_rng(0).standard_normal((2, window, obs_dim)).astype(np.float32)
        actions = np.asarray(agent.act_batch(windows))
        one_by_one = np.stack([np.asarray(agent.act(w)) for w in windows])
        if actions.shape != (2, act_dim) or not np.allclose(actions, one_by_one, atol=1e-5):
            raise _fail(name, "act_batch(windows) must equal act() of each window, stacked")
    check_state(name, agent.state_dict())
    try:
        trial = copy.deepcopy(agent)
    except Exception:
        return  # not copyable: the first real update is checked instead
    device = getattr(agent, "device", torch.device("cpu"))
    devices = [device] if torch.device(device).type == "cuda" else []
    with torch.random.fork_rng(devices=devices):
        g = torch.Generator().manual_seed(0)
        batch = Batch(
            obs=torch.randn(2, window, obs_dim, generator=g).to(device),
            action=(torch.rand(2, act_dim, generator=g) * 2 - 1).to(device),
            reward=torch.randn(2, generator=g).to(device),
            next_obs=torch.randn(2, window, obs_dim, generator=g).to(device),
            not_done=torch.ones(2, device=device),
        )
        check_update_result(name, trial.update(batch))
