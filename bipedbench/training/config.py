"""Run configuration: the training protocol, the environment, and typed dataclass parsing.

Every config is a dataclass. :func:`from_dict` builds one from JSON (``config.json``) and
:func:`with_overrides` from command-line strings; both check names and types against the
dataclass fields and raise :class:`ConfigError` with a readable message.
"""

from __future__ import annotations

import ast
import dataclasses
import inspect
import itertools
import textwrap
import types
import typing
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TypeVar

C = TypeVar("C")


class ConfigError(ValueError):
    """A configuration value or file is invalid."""


@dataclass
class TrainConfig:
    """The training protocol (the paper's). ``None`` fields take the robot's paper value."""

    steps: int | None = None
    """Environment steps to train for (paper: 300,000 Walker2d, 1,000,000 Atlas)."""
    start_steps: int = 10_000
    """Uniformly random actions for the first ``start_steps`` steps; training starts after."""
    expl_noise: float | None = None
    """Std σ of the Gaussian exploration noise on actions in [-1, 1] (0.1 Walker2d, 0.2 Atlas)."""
    eval_every: int = 5_000
    """Evaluate the deterministic policy every ``eval_every`` steps (and at the last step)."""
    eval_episodes: int = 10
    """Episodes per evaluation (on the environment's reward r^d, in a separate env)."""
    batch_size: int = 100
    """Minibatch size of each update."""
    buffer_size: int = 1_000_000
    """Replay buffer capacity (observation slots)."""
    checkpoint_every: int | None = None
    """Save a resumable checkpoint at the first episode end every this many steps
    (default: ``eval_every``)."""
    seed: int = 0
    """Seeds torch, the exploration/sampling generator and every environment reset."""
    log_rerun: bool = False
    """Log the first evaluation episode of every new best policy to ``rerun/best_step<N>.rrd``
    in the run directory (bipedbench envs only)."""
    tensorboard: bool = False
    """Also write TensorBoard event files (``tensorboard/`` in the run directory) with the
    scalars of ``train.csv`` (``train/<column>``) and ``evaluations.csv`` (``eval/<column>``),
    by environment step (needs the ``tensorboard`` extra)."""
    q_error: bool = False
    """Measure the critic's true-Q error (``q_error.csv``; ``bipedbench.analysis.q_error``):
    bipedbench envs, agents with ``q_estimate``, reward specs without gait terms."""
    q_error_every: int = 10_000
    """True Q every this many steps; the estimate over buffer pairs ten times as often."""
    q_error_states: int = 1_000
    """Restored states per true-Q measurement."""
    q_error_horizon: int = 500
    """Steps per true-Q rollout at most."""
    q_error_envs: int = 16
    """True-Q rollouts stepped side by side, the policy acting for all of them in one batched
    call (``analysis.q_error.true_q_lockstep``). An execution setting like ``--threads``:
    the same rollouts as one at a time up to the float rounding of a batched forward pass."""

    def resolved(self, robot: str | None) -> TrainConfig:
        """A copy with the paper's per-robot values filled in and every value checked."""
        atlas = robot == "atlas"
        out = dataclasses.replace(
            self,
            steps=self.steps if self.steps is not None else (1_000_000 if atlas else 300_000),
            expl_noise=self.expl_noise if self.expl_noise is not None else (0.2 if atlas else 0.1),
            checkpoint_every=self.checkpoint_every or self.eval_every,
        )
        out.validate()
        return out

    def validate(self) -> None:
        """Raises :class:`ConfigError` for values outside their domain."""
        positive = ("steps", "eval_every", "eval_episodes", "batch_size", "checkpoint_every")
        positive += ("q_error_every", "q_error_states", "q_error_horizon", "q_error_envs")
        for name in positive:
            value = getattr(self, name)
            if value is not None and value <= 0:
                raise ConfigError(f"{name} must be a positive integer, got {value}")
        if self.start_steps < 0:
            raise ConfigError(f"start_steps must be ≥ 0, got {self.start_steps}")
        if self.expl_noise is not None and self.expl_noise < 0:
            raise ConfigError(f"expl_noise must be ≥ 0, got {self.expl_noise}")
        if self.buffer_size < self.batch_size:
            raise ConfigError(
                f"buffer_size ({self.buffer_size}) must be ≥ batch_size ({self.batch_size})"
            )
        if self.seed < 0:
            raise ConfigError(f"seed must be ≥ 0, got {self.seed}")


MATMUL_PRECISIONS = ("highest", "high", "medium")


@dataclass
class EnvConfig:
    """Which environment to train on: a bipedbench robot on a backend, or any Gymnasium id."""

    backend: str | None = "pybullet"
    """Simulator backend (pybullet or mujoco); ignored when ``env`` is set."""
    robot: str | None = "walker2d"
    """Robot (walker2d or atlas); ignored when ``env`` is set."""
    env: str | None = None
    """A Gymnasium environment id with Box spaces, instead of backend and robot."""
    version: str | None = None
    """Env version of the robot (v0, v1, …); ``None``: the robot's latest, resolved when the
    run starts (config.json records the resolved version). Ignored when ``env`` is set."""
    env_kwargs: dict[str, Any] = field(default_factory=dict)
    """Keyword arguments for ``gymnasium.make``, e.g. ``{"joint_ranges": "roboschool"}``."""

    def tag(self) -> str:
        """A short name for run directories."""
        if self.env:
            return self.env.replace("/", "_")
        return f"{self.robot}-{self.backend}"


@dataclass
class RunConfig:
    """Everything that defines a training run; saved as ``config.json`` in the run dir."""

    agent: str = "atd3_rnn"
    """Registered agent name."""
    agent_config: dict[str, Any] = field(default_factory=dict)
    """The agent's config dataclass as a dict (missing fields take its defaults)."""
    train: TrainConfig = field(default_factory=TrainConfig)
    env: EnvConfig = field(default_factory=EnvConfig)
    reward: str | None = None
    """Training reward spec (the test reward is always r^d); ``None``: ``paper`` on a
    bipedbench robot (the paper's best, r^d − 0.5 + r^s + r^n + r^lhs + r^cg), ``default``
    (r^d) on another Gymnasium env (``--env``), resolved when the run starts."""
    device: str = "auto"
    """Torch device: auto (cuda when available), cpu, cuda, cuda:N."""
    matmul_precision: str = "highest"
    """``torch.set_float32_matmul_precision`` for the run: highest (IEEE fp32, the default),
    high (TF32 on CUDA; no effect on CPUs without TF32), medium (CPU: bf16 multiplies with fp32
    accumulation through oneDNN on CPUs with AMX or avx512_bf16; CUDA: TF32/bf16)."""
    flush_denormal: bool = True
    """Flush denormal floats to zero (x86 FTZ/DAZ) in the training process. Adam's second
    moments of inactive ReLU units decay into the denormal range, where each float operation
    is far slower; only values below 1.2e-38 change."""

    def to_dict(self) -> dict[str, Any]:
        return to_jsonable(self)

    def validate(self) -> None:
        """Raises :class:`ConfigError` for an unknown matmul precision."""
        if self.matmul_precision not in MATMUL_PRECISIONS:
            raise ConfigError(
                f"matmul_precision must be one of {', '.join(MATMUL_PRECISIONS)}, "
                f"got {self.matmul_precision!r}"
            )

    def with_fields(self, overrides: Mapping[str, Any]) -> RunConfig:
        """A copy with ``overrides`` set by dotted path, e.g. ``{"train.eval_every": 500,
        "env.version": "v1", "agent_config.hidden_sizes": "32,32", "reward": "paper"}``;
        values may be strings (converted by field type). Unknown paths raise
        :class:`ConfigError`; agent fields are checked when the agent is built."""
        data = self.to_dict()
        for path, value in overrides.items():
            section, _, name = path.rpartition(".")
            target = data.get(section) if section else data
            known = isinstance(target, dict) and (section == "agent_config" or name in target)
            if not known or section not in ("", "train", "env", "agent_config"):
                raise ConfigError(f"unknown run config field {path!r}")
            target[name] = value
        return RunConfig.from_dict(data)

    @classmethod
    def from_dict(cls, data: Any) -> RunConfig:
        if not isinstance(data, dict):
            raise ConfigError(f"run config must be a JSON object, got {type(data).__name__}")
        data = dict(data)
        env_data = data.pop("env", {})
        if isinstance(env_data, dict) and not env_data.get("env") and "version" not in env_data:
            # Written before env versions existed: every such run trained on v0.
            env_data = {**env_data, "version": "v0"}
        try:
            train = from_dict(TrainConfig, data.pop("train", {}), "train")
            env = from_dict(EnvConfig, env_data, "env")
        except TypeError as exc:
            raise ConfigError(str(exc)) from None
        agent_config = data.get("agent_config", {})
        if not isinstance(agent_config, dict):
            raise ConfigError("agent_config must be a JSON object")
        out = from_dict(cls, {k: v for k, v in data.items() if k != "agent_config"}, "run")
        out.train, out.env, out.agent_config = train, env, agent_config
        return out


def to_jsonable(obj: Any) -> Any:
    """Dataclasses → dicts, tuples → lists, recursively."""
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return {f.name: to_jsonable(getattr(obj, f.name)) for f in dataclasses.fields(obj)}
    if isinstance(obj, dict):
        return {k: to_jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [to_jsonable(v) for v in obj]
    return obj


def _field_types(cls: type) -> dict[str, Any]:
    return typing.get_type_hints(cls)


def _convert(value: Any, tp: Any, name: str) -> Any:
    """Coerces a JSON value or a command-line string to the annotated type ``tp``."""
    origin, args = typing.get_origin(tp), typing.get_args(tp)
    if origin in (typing.Union, types.UnionType):
        is_none = value is None or (isinstance(value, str) and value.lower() in ("none", "null"))
        if is_none and type(None) in args:
            return None
        inner = [a for a in args if a is not type(None)]
        if len(inner) == 1:
            return _convert(value, inner[0], name)
        raise ConfigError(f"{name}: unsupported type {tp}")
    if origin is tuple:
        items = value.split(",") if isinstance(value, str) else value
        if not isinstance(items, (list, tuple)):
            raise ConfigError(f"{name} must be a list, e.g. 400,300; got {value!r}")
        return tuple(_convert(v.strip() if isinstance(v, str) else v, args[0], name) for v in items)
    if origin in (dict, list):
        if not isinstance(value, origin):
            raise ConfigError(f"{name} must be a {origin.__name__}, got {value!r}")
        return value
    if tp is bool:
        if isinstance(value, bool):
            return value
        if isinstance(value, str) and value.lower() in ("true", "1", "yes", "false", "0", "no"):
            return value.lower() in ("true", "1", "yes")
        raise ConfigError(f"{name} must be true or false, got {value!r}")
    if tp is int:
        if isinstance(value, bool):
            raise ConfigError(f"{name} must be an integer, got {value!r}")
        if isinstance(value, int):
            return value
        try:
            number = float(value) if isinstance(value, str) else value
        except ValueError:
            number = None
        if isinstance(number, float) and number.is_integer():
            return int(number)  # accepts "1e6" and "300_000"
        raise ConfigError(f"{name} must be an integer, got {value!r}")
    if tp is float:
        if isinstance(value, bool):
            raise ConfigError(f"{name} must be a number, got {value!r}")
        try:
            return float(value)
        except (TypeError, ValueError):
            raise ConfigError(f"{name} must be a number, got {value!r}") from None
    if tp is str:
        if not isinstance(value, str):
            raise ConfigError(f"{name} must be a string, got {value!r}")
        return value
    if dataclasses.is_dataclass(tp) and isinstance(value, dict):
        return from_dict(tp, value, name)
    raise ConfigError(f"{name}: unsupported type {tp}")


def from_dict(cls: type[C], data: Any, where: str = "") -> C:
    """Builds dataclass ``cls`` from a dict; unknown keys and wrong types → ConfigError."""
    label = f"{where}: " if where else ""
    if not isinstance(data, dict):
        raise ConfigError(f"{label}expected an object with fields of {cls.__name__}, got {data!r}")
    types_ = _field_types(cls)
    names = [f.name for f in dataclasses.fields(cls)]  # type: ignore[arg-type]
    unknown = sorted(set(data) - set(names))
    if unknown:
        raise ConfigError(f"{label}unknown field(s) {unknown} for {cls.__name__}; known: {names}")
    kwargs = {k: _convert(v, types_[k], f"{where}.{k}" if where else k) for k, v in data.items()}
    return cls(**kwargs)


def with_overrides(config: C, overrides: dict[str, str], where: str = "") -> C:
    """A copy of dataclass ``config`` with string ``overrides`` converted to the field types."""
    merged = {**to_jsonable(config), **overrides}
    return from_dict(type(config), merged, where)


def field_docs(cls: type) -> dict[str, str]:
    """Attribute docstrings of a dataclass (the string literal under each field)."""
    try:
        tree = ast.parse(textwrap.dedent(inspect.getsource(cls)))
    except (OSError, TypeError, SyntaxError):
        return {}
    body = tree.body[0].body if tree.body and isinstance(tree.body[0], ast.ClassDef) else []
    docs: dict[str, str] = {}
    for node, after in itertools.pairwise(body):
        if (
            isinstance(node, ast.AnnAssign)
            and isinstance(node.target, ast.Name)
            and isinstance(after, ast.Expr)
            and isinstance(after.value, ast.Constant)
            and isinstance(after.value.value, str)
        ):
            docs[node.target.id] = " ".join(after.value.value.split())
    return docs


def read_config_file(path: Path) -> RunConfig:
    """A :class:`RunConfig` from a JSON file: a bare run config (``RunConfig.to_dict()``) or
    a run directory's ``config.json`` (its ``run`` section)."""
    import json

    try:
        data = json.loads(Path(path).read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ConfigError(f"{path}: not a readable JSON run config ({exc})") from None
    if isinstance(data, dict) and "run" in data:
        data = data["run"]
    try:
        return RunConfig.from_dict(data)
    except ConfigError as exc:
        raise ConfigError(f"{path}: {exc}") from None


def parse_seeds(text: str) -> list[int]:
    """``5`` → 0…4; ``0,3,7``; ``2-4`` → 2, 3, 4; combinations ``0-2,7``."""
    text = text.strip()
    if text.isdigit():
        if int(text) == 0:
            raise ConfigError("--seeds 0: a bare N means seeds 0…N−1; for seed 0 alone give 0-0")
        return list(range(int(text)))
    seeds: list[int] = []
    try:
        for part in text.split(","):
            lo, dash, hi = part.strip().partition("-")
            seeds += list(range(int(lo), int(hi) + 1)) if dash else [int(lo)]
    except ValueError:
        raise ConfigError(f"--seeds takes N, a list 0,3,7 or a range 0-4, got {text!r}") from None
    if len(set(seeds)) != len(seeds) or not seeds:
        raise ConfigError(f"--seeds {text!r}: empty or repeated seeds")
    return seeds


def parse_env_kwargs(text: str | None) -> dict[str, Any]:
    """``KEY=VALUE[,KEY=VALUE…]`` → a dict; values that read as JSON (numbers, true/false,
    null) become those, anything else stays a string."""
    import json

    out: dict[str, Any] = {}
    for item in (text or "").split(","):
        if not item.strip():
            continue
        key, eq, value = item.partition("=")
        if not eq or not key.strip():
            raise ConfigError(
                f"--env-kwargs takes KEY=VALUE pairs separated by commas, got {item!r}"
            )
        try:
            out[key.strip()] = json.loads(value)
        except json.JSONDecodeError:
            out[key.strip()] = value.strip()
    return out
