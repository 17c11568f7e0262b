"""``bipedbench run`` (train: new, from a config, or resumed), ``agents`` and ``envs``.

Agent hyper-parameters are flags generated from the chosen agent's config dataclass, e.g.
``bipedbench run --agent atd3 --beta 0.2 --hidden-sizes 256,256``; ``bipedbench agents NAME``
lists them. The work is the library's: :mod:`bipedbench.training.launch`.
"""

from __future__ import annotations

import dataclasses
import typing
from pathlib import Path
from typing import Annotated, Any, Literal

import typer
from rich.table import Table
from typer.core import TyperCommand

from bipedbench.cli.app import AGENT_HELP, BackendName, RobotName, app, console, fail, flag, given
from bipedbench.rewards.spec import REWARD_SPEC_HELP
from bipedbench.training.config import (
    ConfigError,
    EnvConfig,
    RunConfig,
    TrainConfig,
    field_docs,
    parse_env_kwargs,
    parse_seeds,
    read_config_file,
    to_jsonable,
    with_overrides,
)

_TRAIN = TrainConfig()


def _type_name(tp: Any) -> str:
    if typing.get_origin(tp) is tuple:
        return f"{typing.get_args(tp)[0].__name__},…"
    return getattr(tp, "__name__", str(tp))


def _show(value: Any) -> str:
    return ",".join(map(str, value)) if isinstance(value, (tuple, list)) else str(value)


def _agent_fields(cls: type) -> list[tuple[str, str, Any, str]]:
    """(flag, type, default, doc) for every field of an agent's config dataclass."""
    config_cls = cls.config_class
    hints, docs, defaults = typing.get_type_hints(config_cls), field_docs(config_cls), config_cls()
    return [
        (flag(f.name), _type_name(hints[f.name]), getattr(defaults, f.name), docs.get(f.name, ""))
        for f in dataclasses.fields(config_cls)
    ]


def _agent_flags_epilog() -> str:
    from bipedbench.agents import BUILTIN_AGENTS, AgentRegistryError, agent_registry

    lines = ["Agent hyper-parameters (flags from the agent's config, `bipedbench agents NAME`):"]
    try:
        classes = {name: agent_registry().get(name) for name in agent_registry().names()}
    except AgentRegistryError as exc:  # a broken plugin: list the built-ins and say why
        classes = dict(BUILTIN_AGENTS)
        lines.append(f"(plugin agents not listed: {exc})")
    for name, cls in classes.items():
        flags = ", ".join(f"{flag} {_show(default)}" for flag, _, default, _ in _agent_fields(cls))
        lines.append(f"{name}: {flags}")
    return "\n\n".join(lines)


class _RunCommand(TyperCommand):
    """``run``: its epilog lists every registered agent's flags, plugins included, when the
    help is shown (the registry loads entry points then, not at import)."""

    @property
    def epilog(self) -> str:
        return _agent_flags_epilog()

    @epilog.setter
    def epilog(self, value: str | None) -> None:
        pass


def parse_agent_flags(args: list[str], agent: str | type) -> dict[str, str]:
    """``--name VALUE`` / ``--name=VALUE`` pairs from the leftover arguments, checked against
    the config fields of agent ``agent`` (its name, or its class once resolved; values are
    converted later, by field type)."""
    from bipedbench.agents import get_agent

    cls = get_agent(agent) if isinstance(agent, str) else agent
    fields = {f.name for f in dataclasses.fields(cls.config_class)}
    known = ", ".join(flag(f) for f in sorted(fields))
    out: dict[str, str] = {}
    i = 0
    while i < len(args):
        arg = args[i]
        if not arg.startswith("--") or len(arg) == 2:
            raise ConfigError(f"unexpected argument {arg!r}")
        name, eq, value = arg[2:].partition("=")
        if not eq:
            if i + 1 >= len(args):
                raise ConfigError(f"option {arg} needs a value")
            value, i = args[i + 1], i + 1
        key = name.replace("-", "_")
        if key not in fields:
            raise ConfigError(
                f"no such option: --{name} (not a `run` option, nor a hyper-parameter of agent "
                f"{agent!r}, which has: {known})"
            )
        out[key] = value
        i += 1
    return out


@app.command()
def agents(
    name: Annotated[str | None, typer.Argument(help="Show this agent's hyper-parameters.")] = None,
) -> None:
    """List the registered agents (built-in and from the `bipedbench.agents` entry points)."""
    from bipedbench.agents import agent_registry, get_agent

    try:
        registry = agent_registry()
        if name is not None:
            cls = get_agent(name)
    except ValueError as exc:
        raise fail(str(exc)) from None
    if name is None:
        table = Table("agent", "class", "description")
        for agent in registry.names():
            cls = registry.get(agent)
            summary = (cls.__doc__ or "").strip().splitlines()
            where = f"{cls.__module__}.{cls.__qualname__}"
            table.add_row(agent, where, summary[0] if summary else "")
        console.print(table)
        return
    table = Table("flag", "type", "default", "meaning", title=f"{name} hyper-parameters")
    for name_, type_name, default, doc in _agent_fields(cls):
        table.add_row(name_, type_name, _show(default), doc)
    console.print(table)


@app.command(
    cls=_RunCommand,
    context_settings={"allow_extra_args": True, "ignore_unknown_options": True},
)
def run(
    ctx: typer.Context,
    backend: Annotated[BackendName, typer.Option(help="Simulator.")] = "pybullet",
    robot: Annotated[RobotName, typer.Option(help="Robot.")] = "walker2d",
    env: Annotated[
        str | None,
        typer.Option(help="Any Gymnasium id with Box spaces, instead of --backend/--robot."),
    ] = None,
    env_version: Annotated[
        str | None,
        typer.Option(
            help="Env version of the robot, e.g. v0 (default: its latest, `bipedbench envs`)."
        ),
    ] = None,
    env_kwargs: Annotated[
        str | None,
        typer.Option(
            help="Env keyword arguments KEY=VALUE[,KEY=VALUE…], e.g. joint_ranges=roboschool "
            "(Walker2d v1: paper | roboschool)."
        ),
    ] = None,
    agent: Annotated[str, typer.Option(help=AGENT_HELP)] = "atd3_rnn",
    seed: Annotated[int, typer.Option(help="Random seed.")] = _TRAIN.seed,
    seeds: Annotated[
        str | None,
        typer.Option(
            help="Several seeds in one process, their updates batched (N: seeds 0…N−1, or "
            "0-4, 0,3,7; instead of --seed): run dirs OUT/s<seed>, each a complete single-seed run "
            "(docs/training.md)."
        ),
    ] = None,
    steps: Annotated[
        int | None,
        typer.Option(help="Training steps (default: 300000 walker2d / --env, 1000000 atlas)."),
    ] = None,
    reward: Annotated[
        str | None,
        typer.Option(
            help="Training reward spec (default: paper on a robot, default with --env; "
            "paper_rd is the paper's r^d baseline, paper_authors has the authors' r^s; any gait "
            f"term brings the −0.5 offset): {REWARD_SPEC_HELP}."
        ),
    ] = None,
    out: Annotated[
        Path | None,
        typer.Option(help="New run directory (default: runs/AGENT-ENV-sSEED-TIME)."),
    ] = None,
    start_steps: Annotated[int, typer.Option(help="Random-action steps first.")] = (
        _TRAIN.start_steps
    ),
    expl_noise: Annotated[
        float | None,
        typer.Option(help="Exploration noise σ (default: 0.1 walker2d / --env, 0.2 atlas)."),
    ] = None,
    eval_every: Annotated[int, typer.Option(help="Evaluate every N steps.")] = _TRAIN.eval_every,
    eval_episodes: Annotated[int, typer.Option(help="Episodes per evaluation.")] = (
        _TRAIN.eval_episodes
    ),
    batch_size: Annotated[int, typer.Option(help="Minibatch size.")] = _TRAIN.batch_size,
    buffer_size: Annotated[int, typer.Option(help="Replay buffer slots.")] = _TRAIN.buffer_size,
    checkpoint_every: Annotated[
        int | None, typer.Option(help="Checkpoint every N steps (default: --eval-every).")
    ] = None,
    device: Annotated[str, typer.Option(help="auto (cuda if available), cpu, cuda[:N].")] = "auto",
    matmul_precision: Annotated[
        Literal["highest", "high", "medium"],
        typer.Option(
            help="highest (fp32, default), high (TF32 on CUDA) or medium (bf16 matmuls on CPUs "
            "with AMX/avx512_bf16; TF32/bf16 on CUDA): faster, less exact (docs/training.md)."
        ),
    ] = "highest",
    flush_denormal: Annotated[
        bool, typer.Option(help="Flush denormal floats to zero (faster Adam on x86 CPUs).")
    ] = True,
    tensorboard: Annotated[
        bool,
        typer.Option(
            help="Also log train.csv's and evaluations.csv's scalars as TensorBoard events "
            "(RUN/tensorboard; pip install 'bipedbench[tensorboard]')."
        ),
    ] = False,
    log_rerun: Annotated[
        bool, typer.Option(help="Log each new best policy's evaluation episode to rerun/.")
    ] = False,
    q_error: Annotated[
        bool,
        typer.Option(
            help="Measure the critic's true-Q error into q_error.csv (the paper's: with "
            "--reward paper_rd; costs up to states × horizon env steps per measurement)."
        ),
    ] = False,
    q_error_every: Annotated[
        int, typer.Option(help="True Q every N steps (the estimate every N/10).")
    ] = _TRAIN.q_error_every,
    q_error_states: Annotated[
        int, typer.Option(help="Restored states per true-Q measurement.")
    ] = _TRAIN.q_error_states,
    q_error_horizon: Annotated[
        int, typer.Option(help="Steps per true-Q rollout at most.")
    ] = _TRAIN.q_error_horizon,
    q_error_envs: Annotated[
        int,
        typer.Option(
            help="True-Q rollouts stepped side by side, the policy batched over them (the same "
            "rollouts as one at a time up to float rounding; may be given with --resume)."
        ),
    ] = _TRAIN.q_error_envs,
    resume: Annotated[
        Path | None,
        typer.Option(help="Continue the run in this directory from its last checkpoint."),
    ] = None,
    config_file: Annotated[
        Path | None,
        typer.Option(
            "--config",
            help="Start a new run from a JSON run config (a RunConfig, or a run's config.json "
            "to run it again) instead of the flags; with --out, --threads, --seeds, --progress.",
        ),
    ] = None,
    progress: Annotated[bool, typer.Option(help="Show a progress bar.")] = True,
    threads: Annotated[
        str,
        typer.Option(
            help="Torch CPU threads, or auto: time real updates at 1, 2, 4… threads and keep "
            "the fastest, re-checked as the run goes (docs/training.md). Give a number for "
            "bit-reproducible runs."
        ),
    ] = "auto",
) -> None:
    """Train an agent (default: the paper's Walker2d run on PyBullet).

    Agent hyper-parameters are extra flags, e.g. `--actor-lr 3e-4` (listed below). The run
    directory gets config.json, evaluations.csv, train.csv, checkpoints/ and best_policy.*.
    """
    from bipedbench.training.launch import check_resume_settings, new_run, resume_run
    from bipedbench.training.threads import parse_threads

    typed = [p for p in ctx.params if given(ctx, p)]
    try:
        threads_arg = parse_threads(threads)
        seed_list = None if seeds is None else parse_seeds(seeds)
        if resume is not None:
            check_resume_settings([p for p in typed if p != "resume"] + ctx.args)
            launch = resume_run(
                resume,
                threads_arg,
                steps,
                device if given(ctx, "device") else None,
                q_error_envs if given(ctx, "q_error_envs") else None,
                seed_list,
            )
        else:
            if config_file is not None:
                extra = [flag(p) for p in typed if p not in _CONFIG_SETTINGS] + ctx.args
                if extra:
                    raise ConfigError(
                        "--config gives the whole run config; only --out, --threads, --seeds "
                        f"and --[no-]progress may be given with it, not {', '.join(extra)}"
                    )
                config = read_config_file(config_file)
            else:
                if seeds is not None and given(ctx, "seed"):
                    raise ConfigError("give --seed or --seeds, not both")
                config = _config_from_flags(ctx)
            launch = new_run(config, out, threads_arg, seed_list)
        for line in launch.warnings:
            typer.echo(line, err=True)
        for line in launch.messages:
            typer.echo(line)
    except (ValueError, OSError) as exc:
        raise fail(str(exc)) from None
    if launch.trainer is None:
        return
    try:
        launch.run(progress=progress)
    except KeyboardInterrupt:
        suffix = f" --threads {threads_arg}`" if isinstance(threads_arg, int) else "`"
        at = "" if launch.batched else f" at step {launch.trainer.state.step}"
        message = f"interrupted{at}; continue with `bipedbench run --resume {launch.run_dir}"
        raise fail(message + suffix, 130) from None
    _print_done(launch)


#: What may be given with ``run --config``: where and how the run executes, not what it is.
_CONFIG_SETTINGS = ("config_file", "out", "threads", "seeds", "progress")


def _config_from_flags(ctx: typer.Context) -> RunConfig:
    """The run config the flags of ``bipedbench run`` describe."""
    from bipedbench.agents import get_agent

    p = ctx.params
    if p["env"] is not None and any(given(ctx, n) for n in ("backend", "robot", "env_version")):
        raise ConfigError("--env replaces --backend/--robot/--env-version: give one or the other")
    kwargs = parse_env_kwargs(p["env_kwargs"])
    if p["env"]:
        env_config = EnvConfig(None, None, p["env"], env_kwargs=kwargs)
    else:
        env_config = EnvConfig(
            p["backend"], p["robot"], None, version=p["env_version"], env_kwargs=kwargs
        )
    agent = p["agent"]
    agent_cls = get_agent(agent)  # resolved once, here
    overrides = parse_agent_flags(list(ctx.args), agent_cls)
    agent_config = with_overrides(agent_cls.config_class(), overrides, f"agent {agent}")
    train = TrainConfig(**{f.name: p[f.name] for f in dataclasses.fields(TrainConfig)})
    return RunConfig(
        agent,
        to_jsonable(agent_config),
        train,
        env_config,
        p["reward"],
        p["device"],
        matmul_precision=p["matmul_precision"],
        flush_denormal=p["flush_denormal"],
    )


def _print_done(launch: Any) -> None:
    if launch.batched:
        from bipedbench.training.batched import seed_dir

        trainer = launch.trainer
        for s, t in zip(trainer.seeds, trainer.trainers, strict=True):
            st = t.state
            typer.echo(
                f"Done: seed {s}, {st.step} steps in {seed_dir(launch.run_dir, s)}; best "
                f"evaluation {st.best_return:.2f} at step {st.best_step}."
            )
        typer.echo(f"Compare the seeds: `bipedbench report {launch.run_dir}/s*`.")
        return
    st, run_dir = launch.trainer.state, launch.run_dir
    walks = "" if st.best_walks is None else f" ({st.best_walks:.0%} of its episodes walk)"
    typer.echo(
        f"Done: {st.step} steps in {run_dir}; best evaluation {st.best_return:.2f} "
        f"at step {st.best_step}{walks}.\nLook at it: `bipedbench eval {run_dir}` (re-score, "
        f"--backend for the other simulator), `bipedbench rollout {run_dir} --rrd walk.rrd` "
        f"(rerun), `bipedbench analyze {run_dir}` (gait vs humans), `bipedbench report "
        f"{run_dir}` (table and curves)."
    )


def _env_flag(name: str) -> str:
    """The ``run`` flag of an :class:`EnvConfig` field: ``--backend``, ``--robot``, ``--env``;
    the others carry ``env-`` (``version`` → ``--env-version``)."""
    return flag(name if name in ("backend", "robot", "env") or name.startswith("env_") else
                f"env_{name}")  # fmt: skip


def _run_flag_fields() -> dict[str, str]:
    """``bipedbench run`` flags as run config fields (dotted paths, RunConfig.with_fields),
    generated from the config dataclasses: how a run set's ``--run-args`` become config
    overrides. Other ``--name`` flags are the agent's (``agent_config``)."""
    out = {flag(f.name): f"train.{f.name}" for f in dataclasses.fields(TrainConfig)}
    out |= {_env_flag(f.name): f"env.{f.name}" for f in dataclasses.fields(EnvConfig)}
    nested = ("agent_config", "train", "env")
    out |= {flag(f.name): f.name for f in dataclasses.fields(RunConfig) if f.name not in nested}
    return out


def _bool_fields() -> set[str]:
    """The run config paths whose type is bool: ``--[no-]flag`` switches."""
    paths = {f"train.{f.name}" for f in dataclasses.fields(TrainConfig) if f.type in (bool, "bool")}
    return paths | {f.name for f in dataclasses.fields(RunConfig) if f.type in (bool, "bool")}


_RUN_FLAG_FIELDS = _run_flag_fields()
_BOOL_FIELDS = _bool_fields()


def run_flag_overrides(args: list[str]) -> dict[str, Any]:
    """``bipedbench run`` flags (``--eval-every 500 --env-version v1 --hidden-sizes 32,32``)
    as config overrides (``{"train.eval_every": "500", …, "agent_config.hidden_sizes":
    "32,32"}``); execution settings and run identity (seed, resume, out) are refused."""
    refused = {"--seed", "--seeds", "--out", "--resume", "--config", "--threads", "--progress",
               "--no-progress"}  # fmt: skip
    out: dict[str, Any] = {}
    i = 0
    while i < len(args):
        arg = args[i]
        if not arg.startswith("--") or len(arg) == 2:
            raise ConfigError(f"--run-args: unexpected argument {arg!r}")
        name, eq, value = arg.partition("=")
        negated = name.startswith("--no-") and f"--{name[5:]}" in _RUN_FLAG_FIELDS
        key = f"--{name[5:]}" if negated else name
        if name in refused:
            raise ConfigError(f"--run-args: {name} is set by the run set itself")
        path = _RUN_FLAG_FIELDS.get(key, "agent_config." + key[2:].replace("-", "_"))
        if path in _BOOL_FIELDS and not eq:
            out[path] = not negated
            i += 1
            continue
        if not eq:
            if i + 1 >= len(args):
                raise ConfigError(f"--run-args: option {arg} needs a value")
            value, i = args[i + 1], i + 1
        out[path] = parse_env_kwargs(value) if path == "env.env_kwargs" else value
        i += 1
    return out


@app.command()
def envs() -> None:
    """List the registered environments."""
    from bipedbench.backends import BACKENDS
    from bipedbench.envs import env_id
    from bipedbench.robots.registry import ROBOTS

    table = Table("env id", "robot", "backend", "control step", "max steps", "env kwargs")
    table.columns[0].no_wrap = True
    for robot in ROBOTS.names():
        spec = ROBOTS.get(robot)
        for version in sorted(spec.versions):
            model = spec.model(version)
            for backend in BACKENDS.names():
                latest = " (latest)" if version == spec.latest else ""
                table.add_row(
                    env_id(robot, backend, version) + latest,
                    robot,
                    backend,
                    f"{model.description.control_dt * 1000:g} ms",
                    str(model.task.max_episode_steps),
                    ", ".join(spec.kwargs(version)) or "—",
                )
    console.print(table, crop=False)
