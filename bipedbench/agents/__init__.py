"""The agent registry: the built-in TD3, ATD3, ATD3_RNN and third-party agents.

A third-party package adds an agent through the entry-point group ``bipedbench.agents``::

    [project.entry-points."bipedbench.agents"]
    my_agent = "my_package.agent:MyAgent"

where ``MyAgent`` follows :class:`bipedbench.agents.common.Agent` (a ``config_class``
dataclass, built as ``MyAgent(obs_dim, act_dim, config, device)``). Entry points are read once,
the first time the registry is used; a name that clashes with a registered agent, or an entry
point that cannot be loaded, or whose config breaks the agent contract
(:mod:`bipedbench.agents.contract`), is an :class:`AgentRegistryError`.
"""

from __future__ import annotations

import dataclasses
import importlib.metadata
from typing import Any

import torch

from bipedbench.agents.atd3 import ATD3, ATD3Config
from bipedbench.agents.atd3_rnn import ATD3RNN, ATD3RNNConfig
from bipedbench.agents.common import Agent, Batch
from bipedbench.agents.contract import AgentContractError, check_config_class
from bipedbench.agents.td3 import TD3, TD3Config
from bipedbench.registry import Registry

ENTRY_POINT_GROUP = "bipedbench.agents"

BUILTIN_AGENTS: dict[str, type] = {"td3": TD3, "atd3": ATD3, "atd3_rnn": ATD3RNN}

__all__ = [
    "ATD3",
    "ATD3RNN",
    "BUILTIN_AGENTS",
    "ENTRY_POINT_GROUP",
    "TD3",
    "ATD3Config",
    "ATD3RNNConfig",
    "Agent",
    "AgentContractError",
    "AgentRegistryError",
    "Batch",
    "TD3Config",
    "agent_registry",
    "get_agent",
    "make_agent",
    "reset_agent_registry",
]


class AgentRegistryError(ValueError):
    """A third-party agent could not be registered (duplicate name, broken entry point)."""


_registry: Registry[type] | None = None


def agent_registry() -> Registry[type]:
    """The registry of agent classes (built-ins, then entry points), built on first use."""
    global _registry
    if _registry is None:
        registry: Registry[type] = Registry("agent")
        for name, cls in BUILTIN_AGENTS.items():
            registry.register(name, cls)
        _load_entry_points(registry)
        _registry = registry
    return _registry


def reset_agent_registry() -> None:
    """Forgets the registry so that the next use reads the entry points again."""
    global _registry
    _registry = None


def get_agent(name: str) -> type:
    """The agent class registered as ``name`` (``ValueError`` listing known names otherwise)."""
    return agent_registry().get(name)


def make_agent(
    name: str, obs_dim: int, act_dim: int, config: Any, device: torch.device | str
) -> Agent:
    """Builds agent ``name`` with ``config`` (an instance of its ``config_class``)."""
    cls = get_agent(name)
    if not isinstance(config, cls.config_class):
        raise TypeError(f"agent {name!r} needs a {cls.config_class.__name__}, got {config!r}")
    return cls(obs_dim, act_dim, config, torch.device(device))


def _load_entry_points(registry: Registry[type]) -> None:
    for ep in importlib.metadata.entry_points(group=ENTRY_POINT_GROUP):
        dist = getattr(ep, "dist", None)
        where = f"entry point {ep.name} = {ep.value} (group {ENTRY_POINT_GROUP}"
        where += f", distribution {dist.name})" if dist is not None else ")"
        if ep.name in registry:
            raise AgentRegistryError(
                f"duplicate agent name {ep.name!r}: {where} clashes with an agent that is "
                "already registered"
            )
        try:
            cls = ep.load()
        except Exception as exc:
            raise AgentRegistryError(f"cannot load {where}: {type(exc).__name__}: {exc}") from exc
        config_class = getattr(cls, "config_class", None)
        if not (isinstance(cls, type) and dataclasses.is_dataclass(config_class)):
            raise AgentRegistryError(
                f"{where} must name an agent class with a dataclass `config_class`, got {cls!r}"
            )
        try:
            check_config_class(ep.name, cls)
        except AgentContractError as exc:
            raise AgentRegistryError(f"{exc} ({where})") from None
        registry.register(ep.name, cls)
