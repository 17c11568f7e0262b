"""Shared training infrastructure: replay buffer, loop, evaluation, checkpoints, configs.

The names below are imported from their modules when first used, so that importing one
module (``bipedbench.training.config``, which the command line's flags need) imports
neither torch nor the envs.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from bipedbench.training.buffer import ReplayBuffer
    from bipedbench.training.checkpoint import CheckpointError
    from bipedbench.training.config import ConfigError, EnvConfig, RunConfig, TrainConfig
    from bipedbench.training.evaluation import EvalResult, evaluate
    from bipedbench.training.loop import Trainer
    from bipedbench.training.runs import RunDirError, read_run_config

_MODULES = {
    "ReplayBuffer": "buffer",
    "CheckpointError": "checkpoint",
    "ConfigError": "config",
    "EnvConfig": "config",
    "RunConfig": "config",
    "TrainConfig": "config",
    "EvalResult": "evaluation",
    "evaluate": "evaluation",
    "Trainer": "loop",
    "RunDirError": "runs",
    "read_run_config": "runs",
}

__all__ = [
    "CheckpointError",
    "ConfigError",
    "EnvConfig",
    "EvalResult",
    "ReplayBuffer",
    "RunConfig",
    "RunDirError",
    "TrainConfig",
    "Trainer",
    "evaluate",
    "read_run_config",
]


def __getattr__(name: str) -> Any:
    if name in _MODULES:
        return getattr(importlib.import_module(f"{__name__}.{_MODULES[name]}"), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_MODULES))
