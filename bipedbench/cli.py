"""The ``bipedbench`` command line: ``run`` (train), ``eval`` (re-evaluate), ``agents``,
``envs`` (list the environments), ``rollout`` (log a policy's rollouts to rerun), ``analyze``
(gait similarity to humans).

Agent hyper-parameters are flags generated from the chosen agent's config dataclass, e.g.
``bipedbench run --agent atd3 --beta 0.2 --hidden-sizes 256,256``; ``bipedbench agents NAME``
lists them. Training-protocol numbers have their own flags (``bipedbench run --help``).
"""

from __future__ import annotations

import contextlib
import dataclasses
import json
import time
import typing
from collections.abc import Iterator
from pathlib import Path
from typing import Annotated, Any, Literal

import numpy as np
import typer
from rich.console import Console
from rich.table import Table
from typer.core import TyperCommand

from bipedbench.agents import BUILTIN_AGENTS, AgentRegistryError, agent_registry, get_agent
from bipedbench.backends import BACKENDS
from bipedbench.rewards.spec import REWARD_SPEC_HELP
from bipedbench.robots.registry import ROBOTS
from bipedbench.training.batched import batched_seeds, seed_dir
from bipedbench.training.config import (
    ConfigError,
    EnvConfig,
    RunConfig,
    TrainConfig,
    field_docs,
    to_jsonable,
    with_overrides,
)

app = typer.Typer(
    help="bipedbench: biped walking with gait principles and adversarial critics.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
    rich_markup_mode=None,
)
console = Console()
_TRAIN = TrainConfig()

# Choices from the registries, so `--help` lists them and a wrong name is rejected by the
# parser naming the flag; agents stay strings, since plugins load with the registry.
BackendName = Literal[tuple(BACKENDS.names())]  # type: ignore[valid-type]
RobotName = Literal[tuple(ROBOTS.names())]  # type: ignore[valid-type]
_AGENT_HELP = f"A registered agent: {', '.join(BUILTIN_AGENTS)} or a plugin (`bipedbench agents`)."


def _fail(message: str, code: int = 1) -> typer.Exit:
    typer.echo(f"error: {message}", err=True)
    return typer.Exit(code)


def _given(ctx: typer.Context, param: str) -> bool:
    """Whether ``param`` was typed on the command line (not a default)."""
    source = ctx.get_parameter_source(param)
    return source is not None and source.name == "COMMANDLINE"


def _set_threads(threads: int | None) -> None:
    if threads is not None:
        if threads <= 0:
            raise ConfigError(f"--threads must be positive, got {threads}")
        import torch

        torch.set_num_threads(threads)


def _flag(name: str) -> str:
    return "--" + name.replace("_", "-")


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
        (_flag(f.name), _type_name(hints[f.name]), getattr(defaults, f.name), docs.get(f.name, ""))
        for f in dataclasses.fields(config_cls)
    ]


def _agent_flags_epilog() -> str:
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


def parse_agent_flags(args: list[str], agent: str) -> dict[str, str]:
    """``--name VALUE`` / ``--name=VALUE`` pairs from the leftover arguments, checked against
    agent ``agent``'s config fields (values are converted later, by field type)."""
    cls = get_agent(agent)
    fields = {f.name for f in dataclasses.fields(cls.config_class)}
    known = ", ".join(_flag(f) for f in sorted(fields))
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


def _run_env(path: str | None) -> EnvConfig | None:
    """The robot env a run directory trained on, or ``None``."""
    from bipedbench.training.runs import run_env

    return None if path is None else run_env(Path(path))


def parse_env_kwargs(text: str | None) -> dict[str, Any]:
    """``KEY=VALUE[,KEY=VALUE…]`` → a dict; values that read as JSON (numbers, true/false,
    null) become those, anything else stays a string."""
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


@app.command()
def agents(
    name: Annotated[str | None, typer.Argument(help="Show this agent's hyper-parameters.")] = None,
) -> None:
    """List the registered agents (built-in and from the `bipedbench.agents` entry points)."""
    try:
        registry = agent_registry()
        if name is not None:
            cls = get_agent(name)
    except ValueError as exc:
        raise _fail(str(exc)) from None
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
    for flag, type_name, default, doc in _agent_fields(cls):
        table.add_row(flag, type_name, _show(default), doc)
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
    agent: Annotated[str, typer.Option(help=_AGENT_HELP)] = "atd3_rnn",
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
    from bipedbench.training.loop import Trainer, read_run_config
    from bipedbench.training.threads import parse_threads

    try:
        threads_arg = parse_threads(threads)
        if resume is not None:
            allowed = {"resume", "steps", "device", "progress", "threads", "seeds", "q_error_envs"}
            given = [_flag(p) for p in ctx.params if p not in allowed and _given(ctx, p)]
            if given or ctx.args:
                raise ConfigError(
                    "--resume continues a run with its saved config.json; only --steps, --device, "
                    "--threads, --q-error-envs, --[no-]progress (and --seeds, for a batched run) "
                    "may be given, "
                    f"not {', '.join(given + ctx.args)}"
                )
            batched_root = batched_seeds(resume)
            if seeds is not None:
                if batched_root is None:
                    raise ConfigError(f"--seeds: {resume} is not a batched run (ROOT/s<seed>/)")
                wanted = parse_seeds(seeds)
                missing = sorted(set(wanted) - set(batched_root))
                if missing:
                    raise ConfigError(f"--seeds: {resume} has no seed(s) {missing}")
                batched_root = wanted
            config = read_run_config(
                resume if batched_root is None else seed_dir(resume, batched_root[0])
            )
            if steps is not None:
                config.train.steps = steps
            if _given(ctx, "device"):
                config.device = device
            if _given(ctx, "q_error_envs"):
                config.train.q_error_envs = q_error_envs
            if batched_root is not None:
                _run_batched(config, batched_root, threads_arg, resume, progress, resume=True)
                return
            trainer = Trainer(config, threads_arg)
            run_dir = resume
            if trainer.finished(resume):
                typer.echo(f"{resume} has finished its {trainer.config.train.steps} steps.")
                return
            trainer.resume(resume)
            typer.echo(f"Resuming {resume} at step {trainer.state.step}.")
        else:
            if env is not None and any(_given(ctx, p) for p in ("backend", "robot", "env_version")):
                raise ConfigError(
                    "--env replaces --backend/--robot/--env-version: give one or the other"
                )
            kwargs = parse_env_kwargs(env_kwargs)
            if env:
                env_config = EnvConfig(None, None, env, env_kwargs=kwargs)
            else:
                env_config = EnvConfig(backend, robot, None, version=env_version, env_kwargs=kwargs)
            agent_cls = get_agent(agent)
            overrides = parse_agent_flags(list(ctx.args), agent)
            agent_config = with_overrides(agent_cls.config_class(), overrides, f"agent {agent}")
            train = TrainConfig(
                steps=steps,
                start_steps=start_steps,
                expl_noise=expl_noise,
                eval_every=eval_every,
                eval_episodes=eval_episodes,
                batch_size=batch_size,
                buffer_size=buffer_size,
                checkpoint_every=checkpoint_every,
                seed=seed,
                log_rerun=log_rerun,
                tensorboard=tensorboard,
                q_error=q_error,
                q_error_every=q_error_every,
                q_error_states=q_error_states,
                q_error_horizon=q_error_horizon,
                q_error_envs=q_error_envs,
            )
            config = RunConfig(
                agent,
                to_jsonable(agent_config),
                train,
                env_config,
                reward,
                device,
                matmul_precision=matmul_precision,
                flush_denormal=flush_denormal,
            )
            if seeds is not None:
                if _given(ctx, "seed"):
                    raise ConfigError("give --seed or --seeds, not both")
                seed_list = parse_seeds(seeds)
                stamp = time.strftime("%Y%m%d-%H%M%S")
                root = out or Path("runs") / f"{agent}-{env_config.tag()}-seeds-{stamp}"
                _run_batched(config, seed_list, threads_arg, root, progress, resume=False)
                return
            trainer = Trainer(config, threads_arg)
            resolved = trainer.config.train
            if resolved.steps <= resolved.start_steps:
                typer.echo(
                    f"warning: --steps {resolved.steps} ≤ --start-steps {resolved.start_steps}: "
                    "random actions only, the agent is never updated",
                    err=True,
                )
            stamp = time.strftime("%Y%m%d-%H%M%S")
            run_dir = out or Path("runs") / f"{agent}-{env_config.tag()}-s{seed}-{stamp}"
            trainer.start(run_dir)
            typer.echo(f"Run directory: {run_dir} (config.json, evaluations.csv, train.csv)")
    except (ValueError, OSError) as exc:
        raise _fail(str(exc)) from None

    try:
        trainer.run(progress=progress)
    except KeyboardInterrupt:
        raise _fail(
            f"interrupted at step {trainer.state.step}; continue with "
            f"`bipedbench run --resume {run_dir}"
            + (f" --threads {threads_arg}`" if isinstance(threads_arg, int) else "`"),
            130,
        ) from None
    st = trainer.state
    walks = "" if st.best_walks is None else f" ({st.best_walks:.0%} of its episodes walk)"
    typer.echo(
        f"Done: {st.step} steps in {run_dir}; best evaluation {st.best_return:.2f} "
        f"at step {st.best_step}{walks}.\nLook at it: `bipedbench eval {run_dir}` (re-score, "
        f"--backend for the other simulator), `bipedbench rollout {run_dir} --rrd walk.rrd` "
        f"(rerun), `bipedbench analyze {run_dir}` (gait vs humans), `bipedbench report "
        f"{run_dir}` (table and curves)."
    )


def _run_batched(
    config: Any, seeds: list[int], threads: Any, root: Path, progress: bool, resume: bool
) -> None:
    """`bipedbench run --seeds` / `--resume ROOT` of a batched run: all seeds in one process."""
    from bipedbench.training.batched import BatchedTrainer, seed_dir

    trainer = BatchedTrainer(config, seeds, threads)
    if resume:
        finished = trainer.resume(root)
        if finished:
            typer.echo(f"Finished already: seeds {', '.join(map(str, finished))}.")
        if not trainer.trainers:
            return
        at = ", ".join(
            f"s{s} at {t.state.step}" for s, t in zip(trainer.seeds, trainer.trainers, strict=True)
        )
        typer.echo(f"Resuming {root}: {at}.")
    else:
        trainer.start(root)
        typer.echo(
            f"Run directories: {root}/s{{{','.join(map(str, seeds))}}} (one per seed; "
            f"{root}/batched.csv logs each round of batched updates)"
        )
    try:
        trainer.run(progress=progress)
    except KeyboardInterrupt:
        suffix = f" --threads {threads}`" if isinstance(threads, int) else "`"
        message = f"interrupted; continue with `bipedbench run --resume {root}" + suffix
        raise _fail(message, 130) from None
    for s, t in zip(trainer.seeds, trainer.trainers, strict=True):
        st = t.state
        typer.echo(
            f"Done: seed {s}, {st.step} steps in {seed_dir(root, s)}; best evaluation "
            f"{st.best_return:.2f} at step {st.best_step}."
        )
    typer.echo(f"Compare the seeds: `bipedbench report {root}/s*`.")


@app.command("eval")
def eval_(
    run_dir: Annotated[Path, typer.Argument(help="A run directory written by `bipedbench run`.")],
    backend: Annotated[
        BackendName | None,
        typer.Option(help="Evaluate on this simulator instead (default: the run's)."),
    ] = None,
    robot: Annotated[RobotName | None, typer.Option(help="Robot (default: the run's).")] = None,
    env: Annotated[str | None, typer.Option(help="A Gymnasium id instead.")] = None,
    episodes: Annotated[int, typer.Option(help="Evaluation episodes.")] = 10,
    policy: Annotated[str, typer.Option(help="best (best_policy.pt) or last (checkpoint).")] = (
        "best"
    ),
    seed: Annotated[int | None, typer.Option(min=0, help="Seed (default: the run's).")] = None,
    device: Annotated[str, typer.Option(help="auto, cpu, cuda[:N].")] = "auto",
    as_json: Annotated[bool, typer.Option("--json", help="Print the result as JSON.")] = False,
    threads: Annotated[int | None, typer.Option(help="Torch CPU threads.")] = 1,
) -> None:
    """Re-evaluate a saved policy (deterministic, test reward r^d), e.g. on the other backend."""
    from bipedbench.training.environment import gym_id, make_env
    from bipedbench.training.evaluation import evaluate
    from bipedbench.training.runs import read_run_config, restore_agent

    try:
        _set_threads(threads)
        if episodes <= 0:
            raise ConfigError(f"--episodes must be positive, got {episodes}")
        config = read_run_config(run_dir)
        env_config = config.env
        if env is not None:
            env_config = EnvConfig(None, None, env)
        elif backend is not None or robot is not None:
            if config.env.env and robot is None:
                raise ConfigError(f"the run was trained on --env {config.env.env}; give --robot")
            if config.env.env:
                env_config = EnvConfig(backend or "pybullet", robot, None)
            else:  # same version and env kwargs, another backend or robot
                env_config = dataclasses.replace(
                    config.env,
                    backend=backend or config.env.backend,
                    robot=robot or config.env.robot,
                )
                for name, told in (("robot", robot), ("backend", backend)):
                    trained = getattr(config.env, name)
                    if told is not None and told != trained:
                        typer.echo(
                            f"note: the run trained on {name} {trained}; scoring on {told}",
                            err=True,
                        )
        environment = make_env(env_config)
        agent, step = restore_agent(run_dir, environment, policy, device)
    except (ValueError, OSError) as exc:
        raise _fail(str(exc)) from None
    result = evaluate(agent, environment, episodes, config.train.seed if seed is None else seed)
    summary = {
        "run_dir": str(run_dir),
        "env": gym_id(env_config),
        "policy": policy,
        "policy_step": step,
        "episodes": episodes,
        "mean_return": result.mean_return,
        "std_return": result.std_return,
        "mean_length": result.mean_length,
        "returns": result.returns.tolist(),
        "walks": None if result.verdicts is None else [v.walks for v in result.verdicts],
        "displacement": (
            None if result.verdicts is None else [v.displacement for v in result.verdicts]
        ),
    }
    if as_json:
        typer.echo(json.dumps(summary))
        return
    typer.echo(
        f"{summary['env']}: {policy} policy (step {step}), {episodes} episodes: "
        f"return {result.mean_return:.2f} ± {result.std_return:.2f}, "
        f"length {result.mean_length:.1f}" + (f", {result.walks_text()}" if result.verdicts else "")
    )


@app.command()
def analyze(
    run_dir: Annotated[Path, typer.Argument(help="A run directory written by `bipedbench run`.")],
    episodes: Annotated[int, typer.Option(min=1, help="Deterministic test episodes.")] = 10,
    policy: Annotated[str, typer.Option(help="best (best_policy.pt) or last (checkpoint).")] = (
        "best"
    ),
    reference: Annotated[
        Path | None,
        typer.Option(help="Human gait CSV (default: the packaged Schwartz 2008 reference)."),
    ] = None,
    speed: Annotated[str, typer.Option(help="Speed band of the reference.")] = "Free",
    seed: Annotated[int, typer.Option(min=0, help="Episode i resets with seed + i.")] = 0,
    out: Annotated[
        Path | None, typer.Option(help="Output directory (default: RUN_DIR/analysis).")
    ] = None,
) -> None:
    """Gait similarity to humans of a run's policy (the paper's cosine, DTW, Fréchet,
    cadence, step length, speed); writes gait_similarity.json and gait_curves.png."""
    from bipedbench.run_analysis import analyze_run

    try:
        _, result, png = analyze_run(run_dir, episodes, policy, reference, speed, seed, out)
    except (OSError, RuntimeError, ValueError) as exc:
        raise _fail(str(exc)) from None
    target = out or run_dir / "analysis"
    table = Table("joint", "cosine", "DTW (deg)", "Fréchet (deg)", "in human ±SD band")
    for name, j in result.joints.items():
        table.add_row(
            name, f"{j.cosine:.3f}", f"{j.dtw_deg:.1f}", f"{j.frechet_deg:.1f}", f"{j.in_band:.0%}"
        )
    console.print(table)
    console.print(
        f"similarity (mean cosine) {result.score:.3f} over {result.gaits[0]} right / "
        f"{result.gaits[1]} left gaits; cadence {result.cadence:.1f} steps/min, step length "
        f"{result.step_length:.2f} m, speed {result.speed:.2f} m/s\nwrote "
        f"{target / 'gait_similarity.json'} and {png}",
        highlight=False,
    )


@app.command()
def report(
    run_dirs: Annotated[list[Path], typer.Argument(help="Run directories (any methods, seeds).")],
    out: Annotated[Path, typer.Option(help="Output directory.")] = Path("report"),
    similarity: Annotated[
        bool, typer.Option(help="Also analyze every run's best policy (gait similarity).")
    ] = False,
    episodes: Annotated[int, typer.Option(min=1, help="Episodes per run for --similarity.")] = 10,
    board_episodes: Annotated[
        int,
        typer.Option(
            min=0,
            help="Also measure each run's best policy on the leaderboard's fixed episodes "
            "(100: the board's protocol; cached in RUN/board_return.json) and add the board-"
            "return table; 0: off.",
        ),
    ] = 0,
) -> None:
    """Reward table (the paper's statistic, IQM + 95 % CI, walking seeds), learning curves
    and optionally gait similarity and the board return, as report.md + PNGs."""
    from bipedbench.run_analysis import report_runs

    try:
        path = report_runs(run_dirs, out, similarity, episodes, board_episodes)
    except (ValueError, OSError) as exc:
        raise _fail(str(exc)) from None
    typer.echo(f"wrote {path} and {out / 'learning_curves.png'}")


def _report_run_set(dirs: list[Path], out: Path, similarity: bool, episodes: int) -> None:
    from bipedbench.run_analysis import report_runs

    try:
        path = report_runs(dirs, out, similarity, episodes)
    except (ValueError, OSError) as exc:
        raise _fail(str(exc)) from None
    typer.echo(f"wrote {path} and {out / 'learning_curves.png'}")


reproduce_app = typer.Typer(
    help="Reproduce a paper's experiments with the suite.", rich_markup_mode=None
)
app.add_typer(reproduce_app, name="reproduce")


_BATCH_SEEDS_HELP = (
    "on: the seeds of one configuration share a process (`bipedbench run --seeds`, split "
    "over --jobs processes); off: a process per seed; auto (default): on with CUDA, off on "
    "a CPU, where batched seeds measured no faster (benchmarks/RESULTS.md)."
)


_EXECUTOR_HELP = (
    "local: subprocesses on this machine, --jobs at a time; ray: one Ray task per run (or "
    "batch of seeds), retried if its worker dies; a local cluster of --jobs CPUs unless "
    "--ray-address (pip install 'bipedbench[ray]'; docs/training.md)."
)


# The executor options `reproduce paper` and `sweep` share.
_Executor = Annotated[str, typer.Option(help=_EXECUTOR_HELP)]
_BatchSeeds = Annotated[str, typer.Option(help=_BATCH_SEEDS_HELP)]
_RayAddress = Annotated[
    str | None, typer.Option(help="--executor ray: a running cluster's address.")
]
_RayCpus = Annotated[float, typer.Option(help="--executor ray: CPUs per task.")]
_RayGpus = Annotated[float, typer.Option(help="--executor ray: GPUs per task.")]


@reproduce_app.command("paper")
def reproduce_paper(
    robot: Annotated[RobotName, typer.Option(help="Robot.")] = "walker2d",
    backend: Annotated[
        BackendName | None,
        typer.Option(
            help="Simulator (default: the robot's table's, Walker2d pybullet, Atlas mujoco; "
            "why: bipedbench/reproduce.py)."
        ),
    ] = None,
    seeds: Annotated[
        str, typer.Option(help="Number of seeds (5: seeds 0-4), or a list/range: 0,3,7 or 0-4.")
    ] = "5",
    steps: Annotated[
        int | None, typer.Option(help="Steps per run (default: the paper's, 300k / 1M).")
    ] = None,
    methods: Annotated[
        str | None,
        typer.Option(help="Comma-separated subset of td3_rd, td3_gait, atd3_gait, atd3_rnn_gait."),
    ] = None,
    out: Annotated[Path, typer.Option(help="Root directory of the runs.")] = Path("runs/paper"),
    jobs: Annotated[int, typer.Option(help="Runs at a time (one torch thread each).")] = 0,
    executor: _Executor = "local",
    batch_seeds: _BatchSeeds = "auto",
    ray_address: _RayAddress = None,
    ray_cpus: _RayCpus = 1.0,
    ray_gpus: _RayGpus = 0.0,
    run_args: Annotated[
        str, typer.Option(help="Extra `bipedbench run` flags for every new run, e.g. for tests.")
    ] = "",
    similarity_episodes: Annotated[
        int, typer.Option(min=1, help="Episodes per run for the gait-similarity table.")
    ] = 10,
    q_error: Annotated[
        bool,
        typer.Option(
            help="Also the paper's Q-value-error runs (ATD3, ATD3_RNN on r^d − 0.5; methods "
            "atd3_rd, atd3_rnn_rd) and --q-error on every r^d − 0.5 run."
        ),
    ] = False,
) -> None:
    """Run the paper's table (TD3 + r^d, TD3/ATD3/ATD3_RNN + r^d + r̂^g) at its budget, resumably
    (finished runs are skipped, killed ones resumed), then write ROOT/report/report.md."""
    import shlex

    from bipedbench.reproduce import DEFAULT_BACKEND, paper_specs

    try:
        specs = paper_specs(
            out,
            robot,
            backend or DEFAULT_BACKEND[robot],
            parse_seeds(seeds),
            methods.split(",") if methods else None,
            steps,
            shlex.split(run_args),
            q_error,
        )
        _execute_run_set(specs, jobs, batch_seeds, executor, ray_address, ray_cpus, ray_gpus)
    except (ValueError, OSError) as exc:
        raise _fail(str(exc)) from None
    dirs = [s.run_dir for s in specs]
    _report_run_set(dirs, out / "report", similarity=True, episodes=similarity_episodes)


@app.command()
def sweep(
    agents: Annotated[str, typer.Option(help="Comma-separated agents.")] = "td3",
    rewards: Annotated[str, typer.Option(help="Comma-separated reward specs.")] = "paper",
    backends: Annotated[str, typer.Option(help="Comma-separated backends.")] = "pybullet",
    robots: Annotated[str, typer.Option(help="Comma-separated robots.")] = "walker2d",
    seeds: Annotated[str, typer.Option(help="N (0…N−1), a list 0,3,7 or a range 0-4.")] = "3",
    grid: Annotated[
        Path | None,
        typer.Option(
            help="A TOML file with a [grid] table (agents, rewards, backends, robots, "
            "seeds as lists) instead of the flags."
        ),
    ] = None,
    steps: Annotated[int | None, typer.Option(help="Steps per run (default: the paper's).")] = None,
    out: Annotated[Path, typer.Option(help="Root directory of the runs.")] = Path("runs/sweep"),
    jobs: Annotated[int, typer.Option(help="Runs at a time (one torch thread each).")] = 0,
    executor: _Executor = "local",
    batch_seeds: _BatchSeeds = "auto",
    ray_address: _RayAddress = None,
    ray_cpus: _RayCpus = 1.0,
    ray_gpus: _RayGpus = 0.0,
    run_args: Annotated[str, typer.Option(help="Extra `bipedbench run` flags for new runs.")] = "",
) -> None:
    """Run a grid (agents × rewards × backends × robots × seeds) as ROOT/<config>/s<seed> run
    directories, resumably (finished runs skipped, killed ones resumed), then write
    ROOT/report/report.md."""
    import shlex

    from bipedbench.reproduce import check_grid, grid_specs

    def split(text: str) -> list[str]:
        return [t.strip() for t in text.split(",") if t.strip()]

    try:
        axes = {"agents": split(agents), "rewards": split(rewards), "backends": split(backends),
                "robots": split(robots)}  # fmt: skip
        seed_list = parse_seeds(seeds)
        if grid is not None:
            import tomllib

            table = tomllib.loads(grid.read_text()).get("grid")
            if not isinstance(table, dict):
                raise ConfigError(f"{grid}: needs a [grid] table")
            unknown = sorted(set(table) - {*axes, "seeds"})
            if unknown:
                raise ConfigError(f"{grid}: unknown [grid] key(s) {unknown}")
            axes |= {k: [str(v) for v in table[k]] for k in axes if k in table}
            if "seeds" in table:
                seed_list = [int(v) for v in table["seeds"]]
        check_grid(axes["agents"], axes["rewards"], axes["backends"], axes["robots"])
        specs = grid_specs(out, axes["agents"], axes["rewards"], axes["backends"],
                           axes["robots"], seed_list, steps, shlex.split(run_args))  # fmt: skip
        _execute_run_set(specs, jobs, batch_seeds, executor, ray_address, ray_cpus, ray_gpus)
    except (ValueError, OSError) as exc:
        raise _fail(str(exc)) from None
    _report_run_set([s.run_dir for s in specs], out / "report", similarity=False, episodes=1)


def _execute_run_set(
    specs,
    jobs: int,
    batch_seeds: str = "off",
    executor: str = "local",
    ray_address: str | None = None,
    ray_cpus: float = 1.0,
    ray_gpus: float = 0.0,
) -> None:
    """Runs ``specs`` with the chosen executor (``jobs`` at a time, default one per core);
    ``ValueError`` naming the runs that failed or did not finish."""
    import os

    from bipedbench.reproduce import execute, execute_ray, run_state

    if executor not in ("local", "ray"):
        raise ConfigError(f"--executor takes local or ray, got {executor!r}")
    if batch_seeds not in ("auto", "on", "off"):
        raise ConfigError(f"--batch-seeds takes auto, on or off, got {batch_seeds!r}")
    if batch_seeds == "auto":
        import torch

        batch_seeds = "on" if torch.cuda.is_available() else "off"
    jobs = jobs or max(1, len(os.sched_getaffinity(0)))
    if executor == "ray":
        codes = execute_ray(
            specs, typer.echo, batch_seeds == "on", ray_address, ray_cpus, ray_gpus, jobs
        )
    else:
        codes = execute(specs, jobs, typer.echo, batch_seeds=batch_seeds == "on")
    failed = [str(d) for d, code in codes.items() if code != 0]
    if failed:
        raise ConfigError(f"{len(failed)} run(s) failed (see their .log): {', '.join(failed)}")
    unfinished = [str(s.run_dir) for s in specs if run_state(s) != "finished"]
    if unfinished:
        raise ConfigError(f"not finished: {', '.join(unfinished)}; run the same command again")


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


@app.command()
def robustness(
    run_dir: Annotated[Path, typer.Argument(help="A run directory written by `bipedbench run`.")],
    suite: Annotated[
        str,
        typer.Option(
            help="standard (= standard-v2), standard-v1, or a TOML file with a [perturbations] "
            "table (bipedbench/robustness.py: SUITES)."
        ),
    ] = "standard",
    backends: Annotated[
        str | None, typer.Option(help="Comma-separated (default: the run's, then the other).")
    ] = None,
    episodes: Annotated[int, typer.Option(min=1, help="Deterministic episodes per cell.")] = 10,
    seed: Annotated[int | None, typer.Option(min=0, help="Seed (default: the run's).")] = None,
    out: Annotated[
        Path | None, typer.Option(help="Output directory (default: RUN_DIR/robustness).")
    ] = None,
    progress: Annotated[bool, typer.Option(help="Show a progress bar.")] = True,
) -> None:
    """The run's best policy under a grid of perturbations on both simulators: robustness.csv,
    robustness.md, robustness.png and the robustness score (bipedbench/robustness.py). A
    killed suite resumes where it stopped when run again with the same arguments."""
    from bipedbench.backends import BACKENDS
    from bipedbench.robustness import PARTIAL, load_suite, run_suite, suite_name, write_outputs
    from bipedbench.training.runs import read_run_config

    try:
        config = read_run_config(run_dir)
        grid = load_suite(suite)
        trained = config.env.backend or "pybullet"
        chosen = (
            backends.split(",")
            if backends
            else [trained] + [b for b in BACKENDS.names() if b != trained]
        )
        for b in chosen:
            BACKENDS.get(b)
        seed = config.train.seed if seed is None else seed
        out = out or run_dir / "robustness"
        with _cell_progress(progress) as (on_start, on_cell):
            cells, score = run_suite(run_dir, grid, chosen, episodes, seed,
                                     partial=out / PARTIAL, on_start=on_start,
                                     on_cell=on_cell)  # fmt: skip
        meta = {"run_dir": str(run_dir), "suite": suite_name(suite), "grid": grid,
                "episodes": episodes, "backends": chosen, "seed": seed}  # fmt: skip
        table = write_outputs(cells, score, out, meta)
        (out / PARTIAL).unlink(missing_ok=True)
    except (ValueError, OSError) as exc:
        raise _fail(str(exc)) from None
    typer.echo(table.read_text())
    typer.echo(f"wrote {table.parent}/robustness.csv, .json, .md, .png")


@contextlib.contextmanager
def _cell_progress(enabled: bool) -> Iterator[tuple[Any, Any]]:
    """Yields ``(on_start, on_cell)`` for :func:`bipedbench.robustness.run_suite`: a rich bar
    over the suite's cells with the time left, or a line per resumed suite without a bar."""
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        TextColumn,
        TimeElapsedColumn,
        TimeRemainingColumn,
    )

    bar = Progress(
        TextColumn("robustness"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(),
        TextColumn("ETA"), TimeRemainingColumn(), TextColumn("{task.fields[cell]}"),
        disable=not enabled,
    )  # fmt: skip
    task: list[Any] = []

    def on_start(total: int, reused: int) -> None:
        if reused:
            typer.echo(f"resuming: {reused} of {total} cells already measured")
        task.append(bar.add_task("cells", total=total, completed=reused, cell=""))

    def on_cell(cell: Any) -> None:
        level = "" if cell.level is None else f" {cell.level:g}"
        bar.update(task[0], advance=1, cell=f"{cell.backend} {cell.perturbation}{level}: "
                   f"{cell.mean_return:.1f}")  # fmt: skip

    with bar:
        yield on_start, on_cell


@app.command()
def submit(
    run_dirs: Annotated[list[Path], typer.Argument(help="Finished runs: one method, its seeds.")],
    output: Annotated[Path, typer.Option("-o", "--output", help="The .zip to write.")] = Path(
        "submission.zip"
    ),
    description: Annotated[str, typer.Option(help="Free-text description of the method.")] = "",
    link: Annotated[str, typer.Option(help="A link (paper, code).")] = "",
    add_to: Annotated[
        Path | None,
        typer.Option(
            help="An existing submission of the same method: the runs' seeds join its seeds "
            "(it is verified first; -o may name it)."
        ),
    ] = None,
) -> None:
    """Pack a leaderboard submission: submission.json, each seed's actor as safetensors, the
    sha256 of every file (see leaderboard/README.md)."""
    from bipedbench.leaderboard.submit import make_submission

    try:
        sub = make_submission(run_dirs, output, description, link, add_to)
    except (ValueError, OSError) as exc:
        raise _fail(str(exc)) from None
    best = ", ".join(f"s{s['seed']} {s['best_return']:.1f}" for s in sub["seeds"])
    typer.echo(
        f"wrote {output}: {sub['agent']['name']} + {sub['reward']} on {sub['env']['id']}; "
        f"best {best}"
    )


leaderboard_app = typer.Typer(help="Verify leaderboard submissions.", rich_markup_mode=None)
app.add_typer(leaderboard_app, name="leaderboard")


_BOARD_EPISODES_HELP = (
    "Board episodes per seed and table env (the board's reset seeds; the default is the "
    "board's protocol, fewer only for a quick look)."
)


@leaderboard_app.command("verify")
def leaderboard_verify(
    archive: Annotated[Path, typer.Argument(help="A submission .zip.")],
    episodes: Annotated[int, typer.Option(min=1, help=_BOARD_EPISODES_HELP)] = 100,
    robustness: Annotated[
        bool,
        typer.Option(
            help="Also re-run each claimed robustness grid (slow: the standard suite is 10 "
            "episodes × 31 cells × 2 simulators per seed) and reject a score off by more than "
            "0.02."
        ),
    ] = False,
    time_budget: Annotated[
        float, typer.Option(min=1, help="Seconds one seed's measurement on one env may take.")
    ] = 900.0,
) -> None:
    """Check a submission without trusting it (bounded reads, schema, hashes, tensors), then
    measure every seed on the board's episodes of each table env it is valid for."""
    from bipedbench.leaderboard.verify import verify

    try:
        result = verify(archive, episodes, robustness=robustness, time_budget=time_budget)
    except Exception as exc:  # any archive, however broken: one line
        from bipedbench.leaderboard.build import _one_line

        raise _fail(f"rejected: {_one_line(exc)}") from None
    for table, scores in result.scores.items():
        mark = " (trained here)" if table == result.trained_on else ""
        line = ", ".join(
            f"s{k} {v.mean_return:.1f}"
            + ("" if np.isnan(v.walks_fraction) else f" ({v.walks_fraction:.0%} walk)")
            for k, v in sorted(scores.items())
        )
        typer.echo(f"verified {archive}: {table}{mark}, board return over {episodes} episodes: "
                   f"{line}")  # fmt: skip
    if result.robustness:
        scores = ", ".join(f"s{k} {v:.3f}" for k, v in sorted(result.robustness.items()))
        typer.echo(f"robustness re-run: {scores}")


@leaderboard_app.command("build")
def leaderboard_build(
    submissions: Annotated[Path, typer.Option(help="Directory of submission .zip files.")] = Path(
        "leaderboard/submissions"
    ),
    out: Annotated[Path, typer.Option(help="Output directory.")] = Path("leaderboard/site"),
    episodes: Annotated[int, typer.Option(min=1, help=_BOARD_EPISODES_HELP)] = 100,
    robustness: Annotated[
        bool, typer.Option(help="Also re-run every claimed robustness grid (slow).")
    ] = False,
) -> None:
    """Verify every submission and write LEADERBOARD.md, index.html and the figures (a bad
    archive is listed as rejected, the rest is built)."""
    from bipedbench.leaderboard.build import build

    try:
        path = build(submissions, out, episodes, robustness)
    except (ValueError, OSError) as exc:
        raise _fail(str(exc)) from None
    typer.echo(f"wrote {path}, {out / 'index.html'}")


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


@app.command()
def rollout(
    run_dir_or_checkpoint: str | None = typer.Argument(
        None, help="A training run directory or checkpoint (else use --policy)."
    ),
    backend: Annotated[
        BackendName | None,
        typer.Option(help="Simulator backend (default: the run's, else mujoco)."),
    ] = None,
    robot: Annotated[
        RobotName | None, typer.Option(help="Robot name (default: the run's, else walker2d).")
    ] = None,
    episodes: int = typer.Option(1, min=1, help="Episodes, one rerun recording each."),
    rrd: str = typer.Option("rollout.rrd", help="Output .rrd file."),
    seed: int = typer.Option(0, help="Episode i resets with seed + i."),
    policy: str | None = typer.Option(
        None, help="Built-in policy: random, zero or hold (default: random)."
    ),
    max_steps: int | None = typer.Option(None, min=1, help="Stop episodes after this many steps."),
    png: str | None = typer.Option(
        None, help="Also draw the first episode (poses, joint angles, contacts) to this PNG."
    ),
    spawn: bool = typer.Option(False, help="Open the .rrd in the rerun viewer."),
    video: str | None = typer.Option(
        None,
        help="Also film the first episode (the env's rgb_array side view) to this .gif (or "
        ".mp4 with imageio-ffmpeg), at real speed.",
    ),
    video_shrink: int = typer.Option(
        1, min=1, help="--video: keep every n-th pixel (2: 320 × 240, a quarter the size)."
    ),
) -> None:
    """Run a policy deterministically and log its rollouts to a rerun .rrd file (and, with
    --video, film the first episode)."""
    from bipedbench.backends import BACKENDS
    from bipedbench.rerun_log import check_writable, spawn_viewer, write_rrd
    from bipedbench.robots.registry import ROBOTS
    from bipedbench.rollout import Policy, make_env, make_policy, run_rollout
    from bipedbench.training.environment import make_env as make_config_env
    from bipedbench.training.evaluation import load_run_policy

    def fail(message: str, code: int = 2) -> typer.Exit:
        return _fail(message, code)

    trained = _run_env(run_dir_or_checkpoint)
    if trained is not None:
        told = {"backend": backend, "robot": robot}
        for name, value in told.items():
            if value is not None and value != getattr(trained, name):
                typer.echo(
                    f"note: the run trained on {name} {getattr(trained, name)}; using {value}"
                )
        trained = dataclasses.replace(
            trained, backend=backend or trained.backend, robot=robot or trained.robot
        )
    backend, robot = backend or "mujoco", robot or "walker2d"
    for kind, name, registry in (("backend", backend, BACKENDS), ("robot", robot, ROBOTS)):
        if name not in registry:
            raise fail(f"unknown {kind} {name!r}; known: {', '.join(registry.names())}")
    if run_dir_or_checkpoint is not None and policy is not None:
        raise fail("give either RUN_DIR_OR_CHECKPOINT or --policy, not both")
    policy_name = run_dir_or_checkpoint or policy or "random"
    act: Policy | None = None
    try:
        for out in (rrd, png, video):
            if out is not None:
                check_writable(out)
        if video is not None:
            from bipedbench.video import check_video_path

            check_video_path(video)
        if run_dir_or_checkpoint is None:
            act = make_policy(policy_name, seed)
    except (OSError, ValueError) as e:
        raise fail(str(e)) from None
    try:
        env = make_env(robot, backend) if trained is None else make_config_env(trained)
    except ValueError as e:
        raise fail(str(e)) from None
    try:
        if act is None:
            try:
                act = load_run_policy(policy_name, env)
            except (OSError, RuntimeError, ValueError) as e:
                raise fail(str(e), code=1) from None
        eps = run_rollout(
            env, act, episodes=episodes, seed=seed, max_steps=max_steps, policy_name=policy_name
        )
        try:
            write_rrd(eps, env.unwrapped.robot, rrd)
            if png is not None:
                from bipedbench.rollout_plot import plot_rollout

                plot_rollout(eps[0], env.unwrapped.robot, png)
        except OSError as e:
            raise fail(str(e), code=1) from None
        if video is not None:
            _film(trained, robot, backend, act, seed, max_steps, video, video_shrink)
    finally:
        env.close()
    for ep in eps:
        end = "terminated" if ep.terminated else "truncated"
        console.print(
            f"episode {ep.index} (seed {ep.seed}): {ep.n_steps} steps, {end}, "
            f"return {ep.total_return:.2f}",
            highlight=False,
        )
    console.print(f"wrote {rrd}" + "".join(f" and {p}" for p in (png, video) if p),
                  highlight=False)  # fmt: skip
    if spawn:
        try:
            console.print(spawn_viewer(rrd), highlight=False)
        except RuntimeError as e:
            raise fail(str(e), code=1) from None


def _film(
    trained, robot, backend, act, seed: int, max_steps: int | None, video: str, shrink: int
) -> None:
    """The first episode again (deterministic: the same seed, the same policy), rendered."""
    from bipedbench.rollout import make_env
    from bipedbench.training.environment import make_env as make_config_env
    from bipedbench.video import record_episode, write_video

    if trained is None:
        env = make_env(robot, backend, render_mode="rgb_array")
    else:
        kwargs = {**trained.env_kwargs, "render_mode": "rgb_array"}
        env = make_config_env(dataclasses.replace(trained, env_kwargs=kwargs))
    try:
        frames, seconds = record_episode(env, act, seed, max_steps)
        write_video(frames, video, seconds, shrink)
    except (OSError, RuntimeError, ValueError) as e:
        raise _fail(str(e), 1) from None
    finally:
        env.close()


if __name__ == "__main__":
    app()
