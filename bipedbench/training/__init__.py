"""Shared training infrastructure: replay buffer, loop, evaluation, checkpoints, configs."""

from bipedbench.training.buffer import ReplayBuffer
from bipedbench.training.checkpoint import CheckpointError
from bipedbench.training.config import ConfigError, EnvConfig, RunConfig, TrainConfig
from bipedbench.training.evaluation import EvalResult, evaluate
from bipedbench.training.loop import Trainer
from bipedbench.training.runs import RunDirError, read_run_config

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
