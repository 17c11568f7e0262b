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


def main() -> None:
    app()


if __name__ == "__main__":
    main()
