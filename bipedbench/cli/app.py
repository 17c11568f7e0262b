"""The Typer application, its console, and what every command group shares: the error exit,
the registries' names as choices, and which options were typed.

Starting the command line (``bipedbench --help``) imports no simulator, no torch and no
matplotlib: each command imports what it needs when it runs (``tests/cli`` checks it)."""

from __future__ import annotations

from typing import Literal

import typer
from rich.console import Console

from bipedbench.backends import BACKENDS
from bipedbench.robots.registry import ROBOTS
from bipedbench.training.config import ConfigError

app = typer.Typer(
    help="bipedbench: biped walking with gait principles and adversarial critics.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
    rich_markup_mode=None,
)
console = Console()

# Choices from the registries, so `--help` lists them and a wrong name is rejected by the
# parser naming the flag; agents stay strings, since plugins load with the registry.
BackendName = Literal[tuple(BACKENDS.names())]  # type: ignore[valid-type]
RobotName = Literal[tuple(ROBOTS.names())]  # type: ignore[valid-type]
#: ``bipedbench.agents.BUILTIN_AGENTS``' names, spelled here since that registry imports
#: torch (a test checks they agree).
BUILTIN_AGENT_NAMES = ("td3", "atd3", "atd3_rnn")
AGENT_HELP = (
    f"A registered agent: {', '.join(BUILTIN_AGENT_NAMES)} or a plugin (`bipedbench agents`)."
)


def fail(message: str, code: int = 1) -> typer.Exit:
    """Prints ``error: message`` to stderr; raise the returned exit."""
    typer.echo(f"error: {message}", err=True)
    return typer.Exit(code)


def given(ctx: typer.Context, param: str) -> bool:
    """Whether ``param`` was typed on the command line (not a default)."""
    source = ctx.get_parameter_source(param)
    return source is not None and source.name == "COMMANDLINE"


def flag(name: str) -> str:
    """``eval_every`` → ``--eval-every``."""
    return "--" + name.replace("_", "-")


def set_threads(threads: int | None) -> None:
    """Torch CPU threads for a command that evaluates (not a training run's setting)."""
    if threads is not None:
        if threads <= 0:
            raise ConfigError(f"--threads must be positive, got {threads}")
        import torch

        torch.set_num_threads(threads)
