"""Starting the command line imports no simulator, no torch and no matplotlib (issue 41):
``bipedbench --help`` and ``import bipedbench.cli`` stay cheap; a command imports what it
needs when it runs."""

from __future__ import annotations

import subprocess
import sys

import pytest

HEAVY = ("torch", "mujoco", "pybullet", "dm_control", "matplotlib", "rliable")


def _heavy_after(code: str) -> list[str]:
    """The heavy packages a fresh interpreter holds after running ``code``."""
    probe = f"{code}\nimport sys\nprint(' '.join(sorted({{m.split('.')[0] for m in sys.modules}})))"
    done = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True,
                          timeout=120, check=True)  # fmt: skip
    loaded = set(done.stdout.split())
    return [m for m in HEAVY if m in loaded]


@pytest.mark.parametrize(
    "code",
    [
        "import bipedbench.cli",
        "from bipedbench.cli import app\ntry:\n    app(['--help'], prog_name='bipedbench')\n"
        "except SystemExit:\n    pass",
        "from bipedbench.cli import app\ntry:\n    app(['leaderboard', 'build', '--help'], "
        "prog_name='bipedbench')\nexcept SystemExit:\n    pass",
    ],
    ids=["import", "--help", "leaderboard build --help"],
)
def test_the_command_line_starts_without_simulators_torch_or_matplotlib(code):
    assert _heavy_after(code) == []


def test_the_help_names_the_builtin_agents():
    from bipedbench.agents import BUILTIN_AGENTS
    from bipedbench.cli.app import BUILTIN_AGENT_NAMES

    assert tuple(BUILTIN_AGENTS) == BUILTIN_AGENT_NAMES
