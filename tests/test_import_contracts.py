"""The layer contracts see every import the code makes: a violation put in on purpose, in a
copy of the package, breaks ``lint-imports`` (the contracts of ``pyproject.toml``)."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _not_python(folder: str, names: list[str]) -> list[str]:
    """What the linter does not read: every file but Python's, and caches."""
    return [n for n in names if n == "__pycache__"
            or not (n.endswith(".py") or os.path.isdir(os.path.join(folder, n)))]  # fmt: skip


@pytest.fixture(scope="module")
def lint(tmp_path_factory):
    """Runs ``lint-imports`` on a copy of ``bipedbench/`` with one line appended to a module;
    returns (exit code, output)."""
    base = tmp_path_factory.mktemp("contracts")

    def run(module: str | None = None, line: str = "") -> tuple[int, str]:
        copy = base / (module or "clean").replace("/", "_")
        for package in ("bipedbench", "benchmarks", "tests"):  # the contracts' root packages
            shutil.copytree(ROOT / package, copy / package, ignore=_not_python)
        shutil.copy(ROOT / "pyproject.toml", copy / "pyproject.toml")
        if module is not None:
            with (copy / module).open("a") as f:
                f.write(f"\n{line}  # noqa\n")
        # the copy first on the path, so the linter reads it, not the installed package
        env = {**os.environ, "PYTHONPATH": str(copy)}
        lint_imports = Path(sys.executable).with_name("lint-imports")
        done = subprocess.run([str(lint_imports), "--no-cache"], cwd=copy, env=env,
                              capture_output=True, text=True)  # fmt: skip
        return done.returncode, done.stdout + done.stderr

    return run


def test_the_unchanged_package_keeps_every_contract(lint):
    code, output = lint()
    assert code == 0, output
    assert "0 broken" in output


def test_core_importing_an_agent_breaks_the_core_contract(lint):
    code, output = lint("bipedbench/robots/model.py", "import bipedbench.agents.td3")
    assert code != 0
    assert "the leaderboard or the CLI BROKEN" in output.replace("\n", " ")


def test_an_agent_importing_a_backend_breaks_the_agents_contract(lint):
    code, output = lint("bipedbench/agents/td3.py", "import bipedbench.backends.mujoco_backend")
    assert code != 0
    assert "no env, simulator, training or CLI BROKEN" in output.replace("\n", " ")


def test_a_backend_importing_the_task_breaks_the_backends_contract(lint):
    code, output = lint("bipedbench/backends/mujoco_backend.py", "import bipedbench.envs.task")
    assert code != 0
    assert "Backends hold simulator code only: no env, task, rewards or agents BROKEN" in output
