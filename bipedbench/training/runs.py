"""A run directory on disk: its config, its environment, its saved policies.

The one place that reads runs back — ``bipedbench eval``, ``rollout``, ``analyze``,
``report`` and the training loop's resume all come here — and it imports nothing above it
(no training loop, no rollout), so every reader can use it.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import gymnasium as gym
import torch

from bipedbench.agents import get_agent
from bipedbench.agents.common import Agent
from bipedbench.training.checkpoint import load_checkpoint, load_tensors, read_json
from bipedbench.training.config import ConfigError, EnvConfig, RunConfig, from_dict

#: The best policy's actor alone, as safetensors: what a committed run keeps (its full
#: ``best_policy.pt`` — critics, optimisers — stays out of the repository), enough for
#: ``eval``, ``analyze``, ``robustness`` and ``rollout``.
ACTOR_FILE = "best_policy.safetensors"


def load_actor(path: Path) -> dict[str, torch.Tensor]:
    """An actor's tensors from a safetensors file (raw tensors: nothing is unpickled)."""
    from safetensors import SafetensorError
    from safetensors.torch import load_file

    try:
        return load_file(str(path))
    except (SafetensorError, OSError, ValueError) as exc:
        raise ConfigError(f"{path}: not a readable safetensors actor ({exc})") from None


class RunDirError(ValueError):
    """The run directory cannot be used (exists already, or is not a run directory)."""


def read_run_config(run_dir: Path) -> RunConfig:
    """The :class:`RunConfig` saved in ``run_dir/config.json``."""
    path = run_dir / "config.json"
    if not path.is_file():
        raise RunDirError(f"{run_dir} is not a bipedbench run directory (no config.json)")
    data = read_json(path)
    if not isinstance(data, dict) or "run" not in data:
        raise ConfigError(f"{path}: malformed config (no 'run' section)")
    try:
        config = RunConfig.from_dict(data["run"])
        check_saved_config(config, data.get("gym_id"))
    except ValueError as exc:
        raise ConfigError(f"{path}: {exc}") from None
    return config


def check_saved_config(config: RunConfig, gym_id: str | None) -> None:
    """Validates a config read back as strictly as ``bipedbench run`` does, and that its
    env is the one the run trained on (``gym_id`` as recorded at the start); raises
    ``ValueError`` naming the field."""
    from bipedbench.rewards.spec import parse_reward_spec
    from bipedbench.training.environment import gym_id as env_gym_id

    config.validate()
    config.train.validate()
    if config.reward is not None:
        parse_reward_spec(config.reward)
    if not config.env.env:
        from bipedbench.robots.registry import ROBOTS

        name = env_gym_id(config.env)  # unknown robot, backend or version: ValueError
        ROBOTS.get(config.env.robot or "").model(config.env.version, **config.env.env_kwargs)
        if gym_id is not None and name != gym_id:
            raise ValueError(
                f"run.env names {name}, but the run trained on {gym_id} (config.json edited?)"
            )
    elif gym_id is not None and config.env.env != gym_id:
        raise ValueError(f"run.env.env is {config.env.env}, but the run trained on {gym_id}")


def locate_run(path: Path) -> tuple[Path, str | Path]:
    """(run directory, policy) of a run directory (its ``best`` policy) or of a policy file
    inside one: ``RUN/best_policy.pt`` or a checkpoint ``RUN/checkpoints/step_<N>.pt``."""
    path = Path(path)
    if not path.is_file():
        return path, "best"
    if path.name == "best_policy.pt":
        return path.parent, "best"
    if path.parent.name == "checkpoints" and path.suffix == ".pt":
        return path.parent.parent, path
    raise RunDirError(f"{path} is a file but not a run's best_policy.pt or checkpoints/step_<N>.pt")


def trained_env(run_dir: Path) -> EnvConfig:
    """The env a run trained on, as its config gives it: robot × backend with its version and
    env kwargs, or its ``--env`` id. The one place every command that loads a run (eval,
    rollout, analyze, robustness, submit) resolves it. ``run_dir`` may also be a policy file
    inside one (:func:`locate_run`); a directory that is not a readable run raises
    :class:`RunDirError` (a ``ValueError``)."""
    run_dir, _ = locate_run(Path(run_dir))
    if not (Path(run_dir) / "config.json").is_file():
        raise RunDirError(f"{run_dir} is not a run directory (no config.json)")
    return read_run_config(Path(run_dir)).env


def run_env(run_dir: Path) -> EnvConfig | None:
    """:func:`trained_env` for a run on a bipedbench robot; ``None`` for a ``--env`` run or a
    directory that is not a readable run."""
    try:
        env = trained_env(run_dir)
    except ValueError:
        return None
    return None if env.env else env


def resolve_device(name: str) -> torch.device:
    """``auto`` → cuda when available, else cpu; other names must be usable devices."""
    if name == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    try:
        device = torch.device(name)
    except RuntimeError as exc:
        raise ConfigError(f"invalid device {name!r}: {exc}") from None
    if device.type == "cuda" and not torch.cuda.is_available():
        raise ConfigError(f"device {name!r} requested but CUDA is not available")
    return device


def load_policy(run_dir: Path, which: str | Path) -> tuple[dict[str, Any], int]:
    """Agent state of the ``best`` policy, the ``last`` checkpoint, or the checkpoint file
    ``which`` (a path), and its step. A run with only :data:`ACTOR_FILE` gives
    ``{"actor": …}`` for ``best``."""
    if isinstance(which, Path):
        meta = read_json(which.with_suffix(".json"))
        return load_tensors(which)["agent"], int(meta["step"])
    if which == "best":
        if not (run_dir / "best_policy.pt").is_file() and (run_dir / ACTOR_FILE).is_file():
            return {"actor": load_actor(run_dir / ACTOR_FILE)}, policy_step(run_dir, "best")
        return load_tensors(run_dir / "best_policy.pt")["agent"], policy_step(run_dir, "best")
    if which == "last":
        tensors, meta = load_checkpoint(run_dir)
        return tensors["agent"], int(meta["step"])
    raise ValueError(f"policy must be 'best' or 'last', got {which!r}")


def policy_step(run_dir: Path, which: str) -> int:
    """The training step of a run's ``best`` policy or ``last`` checkpoint (metadata only)."""
    if which == "best":
        return int(read_json(Path(run_dir) / "best_policy.json")["step"])
    if which == "last":
        return int(read_json(Path(run_dir) / "checkpoints" / "latest.json")["step"])
    raise ValueError(f"policy must be 'best' or 'last', got {which!r}")


def restore_agent(
    run_dir: Path, env: gym.Env, which: str | Path = "best", device: str = "cpu"
) -> tuple[Agent, int]:
    """The agent of a run directory with its ``best`` or ``last`` policy, sized for ``env``.

    Returns the agent and the training step the policy comes from. A policy that does not
    fit ``env`` (other observation or action size) raises ``ConfigError``.
    """
    config = read_run_config(run_dir)
    agent_cls = get_agent(config.agent)
    agent_config = from_dict(agent_cls.config_class, config.agent_config, "agent_config")
    obs_dim, act_dim = env.observation_space.shape[0], env.action_space.shape[0]
    agent = agent_cls(obs_dim, act_dim, agent_config, resolve_device(device))
    state, step = load_policy(run_dir, which)
    try:
        if set(state) == {"actor"}:  # a committed run's actor alone (ACTOR_FILE)
            agent.actor.load_state_dict(state["actor"])
        else:
            agent.load_state_dict(state)
    except (KeyError, RuntimeError, ValueError) as exc:
        raise ConfigError(
            f"the saved policy does not fit {env.spec.id if env.spec else env} "
            f"(obs {obs_dim}, act {act_dim}): {exc}"
        ) from None
    return agent, step


def retarget_env(
    trained: EnvConfig,
    backend: str | None = None,
    robot: str | None = None,
    env: str | None = None,
) -> tuple[EnvConfig, list[str]]:
    """The env to run a trained policy on: the run's own (``trained``), or another backend
    or robot with the same version and env kwargs, or any Gymnasium id ``env``. Returns it
    with notes for the user where it differs from the run's. A run trained on ``--env``
    needs a ``robot`` to move to a bipedbench robot."""
    if env is not None:
        return EnvConfig(None, None, env), []
    if backend is None and robot is None:
        return trained, []
    if trained.env:
        if robot is None:
            raise ConfigError(f"the run was trained on --env {trained.env}; give --robot")
        return EnvConfig(backend or "pybullet", robot, None), []
    notes = [
        f"note: the run trained on {name} {getattr(trained, name)}; running on {told}"
        for name, told in (("robot", robot), ("backend", backend))
        if told is not None and told != getattr(trained, name)
    ]
    moved = EnvConfig(
        backend or trained.backend,
        robot or trained.robot,
        None,
        version=trained.version,
        env_kwargs=dict(trained.env_kwargs),
    )
    return moved, notes
