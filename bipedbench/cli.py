"""The ``bipedbench`` command line."""

from __future__ import annotations

import typer
from rich.console import Console
from rich.table import Table

app = typer.Typer(
    help="bipedbench: biped walking with RL on PyBullet and MuJoCo.",
    no_args_is_help=True,
    pretty_exceptions_enable=False,
)
console = Console()


@app.callback()
def _root() -> None:
    """bipedbench: biped walking with RL on PyBullet and MuJoCo."""


@app.command()
def envs() -> None:
    """List the registered environments."""
    from bipedbench.backends import BACKENDS
    from bipedbench.envs import env_id
    from bipedbench.robots.registry import ROBOTS

    table = Table("env id", "robot", "backend", "control step", "max steps")
    table.columns[0].no_wrap = True
    for robot in ROBOTS.names():
        spec = ROBOTS.get(robot)
        for backend in BACKENDS.names():
            table.add_row(
                env_id(robot, backend),
                robot,
                backend,
                f"{spec.description.control_dt * 1000:g} ms",
                str(spec.task.max_episode_steps),
            )
    console.print(table, crop=False)


@app.command()
def rollout(
    run_dir_or_checkpoint: str | None = typer.Argument(
        None, help="A training run directory or checkpoint (else use --policy)."
    ),
    backend: str = typer.Option("mujoco", help="Simulator backend."),
    robot: str = typer.Option("walker2d", help="Robot name."),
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
) -> None:
    """Run a policy deterministically and log its rollouts to a rerun .rrd file."""
    from bipedbench.backends import BACKENDS
    from bipedbench.rerun_log import check_writable, spawn_viewer, write_rrd
    from bipedbench.robots.registry import ROBOTS
    from bipedbench.rollout import Policy, load_policy, make_env, make_policy, run_rollout

    def fail(message: str, code: int = 2) -> typer.Exit:
        Console(stderr=True).print(f"[red]error:[/red] {message}", highlight=False, soft_wrap=True)
        return typer.Exit(code)

    for kind, name, registry in (("backend", backend, BACKENDS), ("robot", robot, ROBOTS)):
        if name not in registry:
            raise fail(f"unknown {kind} {name!r}; known: {', '.join(registry.names())}")
    if run_dir_or_checkpoint is not None and policy is not None:
        raise fail("give either RUN_DIR_OR_CHECKPOINT or --policy, not both")
    policy_name = run_dir_or_checkpoint or policy or "random"
    act: Policy | None = None
    try:
        for out in (rrd, png):
            if out is not None:
                check_writable(out)
        if run_dir_or_checkpoint is None:
            act = make_policy(policy_name, seed)
    except (OSError, ValueError) as e:
        raise fail(str(e)) from None
    env = make_env(robot, backend)
    try:
        if act is None:
            try:
                act = load_policy(policy_name, env)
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
    finally:
        env.close()
    for ep in eps:
        end = "terminated" if ep.terminated else "truncated"
        console.print(
            f"episode {ep.index} (seed {ep.seed}): {ep.n_steps} steps, {end}, "
            f"return {ep.total_return:.2f}",
            highlight=False,
        )
    console.print(f"wrote {rrd}" + (f" and {png}" if png else ""), highlight=False)
    if spawn:
        try:
            console.print(spawn_viewer(rrd), highlight=False)
        except RuntimeError as e:
            raise fail(str(e), code=1) from None


def main() -> None:
    app()


if __name__ == "__main__":
    main()
