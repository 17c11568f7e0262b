"""Recorded rollouts of a trained run or a built-in policy: ``bipedbench rollout``'s work.

:func:`record_rollouts` runs the policy deterministically on the run's env (or another
backend or robot), writes the rerun ``.rrd``, and optionally a PNG strip of the first
episode and a video of it (the env's ``rgb_array`` view, replayed with the same seed).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path

from bipedbench.envs.biped_env import BipedEnv
from bipedbench.rollouts.rerun_log import check_writable, write_rrd
from bipedbench.rollouts.rollout import Episode, Policy, make_env, make_policy, run_rollout
from bipedbench.training.config import EnvConfig
from bipedbench.training.environment import make_env as make_config_env
from bipedbench.training.evaluation import load_run_policy
from bipedbench.training.runs import retarget_env, trained_env


class RolloutInputError(ValueError):
    """The request itself is wrong (names, paths, options); nothing was run."""


@dataclass
class Recording:
    """What :func:`record_rollouts` did."""

    episodes: list[Episode]
    written: list[str]
    """The files written, the .rrd first."""
    notes: list[str] = field(default_factory=list)


def record_rollouts(
    source: str | None = None,
    backend: str | None = None,
    robot: str | None = None,
    episodes: int = 1,
    rrd: str = "rollout.rrd",
    seed: int = 0,
    policy: str | None = None,
    max_steps: int | None = None,
    png: str | None = None,
    video: str | None = None,
    video_shrink: int = 1,
) -> Recording:
    """Rollouts of ``source`` (a run directory or checkpoint) or of the built-in ``policy``
    (random, zero, hold; default random) on ``robot`` × ``backend`` (default: the run's,
    else walker2d on mujoco). Raises :class:`RolloutInputError` for a bad request, and
    ``OSError``/``RuntimeError``/``ValueError`` when a policy cannot be loaded or a file
    written."""
    from bipedbench.backends import BACKENDS
    from bipedbench.robots.registry import ROBOTS

    trained = None
    if source is not None:
        try:
            trained = trained_env(Path(source))  # the run's own env, a --env id included
        except ValueError:
            trained = None  # not a run: the policy loader says why below
    notes: list[str] = []
    if trained is not None:
        try:
            trained, notes = retarget_env(trained, backend, robot)
        except ValueError as exc:
            raise RolloutInputError(str(exc)) from None
    if trained is None or not trained.env:
        backend = backend or (trained.backend if trained else "mujoco")
        robot = robot or (trained.robot if trained else "walker2d")
        for kind, name, registry in (("backend", backend, BACKENDS), ("robot", robot, ROBOTS)):
            if name not in registry:
                raise RolloutInputError(
                    f"unknown {kind} {name!r}; known: {', '.join(registry.names())}"
                )
    if source is not None and policy is not None:
        raise RolloutInputError("give either RUN_DIR_OR_CHECKPOINT or --policy, not both")
    policy_name = source or policy or "random"
    act: Policy | None = None
    try:
        for out in (rrd, png, video):
            if out is not None:
                check_writable(out)
        if video is not None:
            from bipedbench.rollouts.video import check_video_path

            check_video_path(video)
        if source is None:
            act = make_policy(policy_name, seed)
        env = make_env(robot, backend) if trained is None else make_config_env(trained)
    except (OSError, ValueError) as exc:
        raise RolloutInputError(str(exc)) from None
    if not isinstance(env.unwrapped, BipedEnv):
        env.close()
        raise RolloutInputError(
            f"the run trained on --env {trained.env}, which is not a bipedbench robot env: "
            "rollout records bipedbench robots; give --robot (and --backend) to roll the "
            "policy out on one"
        )
    try:
        if act is None:
            act = load_run_policy(policy_name, env)
        eps = run_rollout(
            env, act, episodes=episodes, seed=seed, max_steps=max_steps, policy_name=policy_name
        )
        write_rrd(eps, env.unwrapped.robot, rrd)
        if png is not None:
            from bipedbench.rollouts.rollout_plot import plot_rollout

            plot_rollout(eps[0], env.unwrapped.robot, png)
    finally:
        env.close()
    if video is not None:
        film(trained, robot, backend, act, seed, max_steps, video, video_shrink)
    return Recording(eps, [p for p in (rrd, png, video) if p], notes)


def film(
    trained: EnvConfig | None,
    robot: str,
    backend: str,
    act: Policy,
    seed: int,
    max_steps: int | None,
    video: str,
    shrink: int = 1,
) -> None:
    """The first episode again (deterministic: the same seed, the same policy), rendered
    to ``video``."""
    from bipedbench.rollouts.video import record_episode, write_video

    if trained is None:
        env = make_env(robot, backend, render_mode="rgb_array")
    else:
        kwargs = {**trained.env_kwargs, "render_mode": "rgb_array"}
        env = make_config_env(dataclasses.replace(trained, env_kwargs=kwargs))
    try:
        frames, seconds = record_episode(env, act, seed, max_steps)
        write_video(frames, video, seconds, shrink)
    finally:
        env.close()
