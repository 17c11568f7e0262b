"""The package's folders are its layers: every folder is in the README's architecture table,
and the flat module names of earlier releases still import their modules."""

from __future__ import annotations

import importlib
import subprocess
import sys
from pathlib import Path

import pytest

import bipedbench

ROOT = Path(__file__).resolve().parents[1]


def test_every_folder_has_a_row_in_the_readme_architecture_table():
    readme = (ROOT / "README.md").read_text()
    table = readme.split("## Architecture", 1)[1].split("\n## ", 1)[0]
    folders = sorted(p.name for p in (ROOT / "bipedbench").iterdir()
                     if (p / "__init__.py").is_file())  # fmt: skip
    assert folders, "no subpackage found"
    for name in folders:
        assert f"`bipedbench/{name}/`" in table, f"bipedbench/{name}/ has no row"
    for top in ("backends", "agents", "benchmarks", "tests"):
        assert f"`{top}/`" in table


@pytest.mark.parametrize("old", sorted(bipedbench.MOVED))
def test_an_old_module_name_imports_the_module_it_moved_to_with_a_warning(old):
    sys.modules.pop(old, None)
    with pytest.warns(
        DeprecationWarning, match=f"{old} is now .* stops importing in bipedbench 0.3"
    ):
        module = importlib.import_module(old)
    assert module is importlib.import_module(bipedbench.MOVED[old])


def test_the_documented_public_names_still_import():
    for old in ("bipedbench.rerun_log", "bipedbench.wrappers"):
        sys.modules.pop(old, None)
    with pytest.warns(DeprecationWarning):
        from bipedbench.rerun_log import log_rollout
        from bipedbench.wrappers import GaitReward
    from bipedbench.rollouts.rerun_log import log_rollout as moved

    assert log_rollout is moved
    assert GaitReward.__module__ == "bipedbench.envs.wrappers"


def _modules_after(statement: str) -> set[str]:
    """The bipedbench modules (and simulators, torch) a fresh interpreter holds after
    ``statement``."""
    code = (f"import sys; {statement}; "
            "print(' '.join(m for m in sys.modules if m.split('.')[0] in "
            "('bipedbench', 'torch', 'mujoco', 'pybullet', 'dm_control')))")  # fmt: skip
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    return set(done.stdout.split())


ROBOT_MODULES = {"bipedbench.robots.walker2d", "bipedbench.robots.atlas",
                 "bipedbench.robots.atlas_v2", "bipedbench.robots.model"}  # fmt: skip


def test_import_bipedbench_registers_the_ids_and_builds_nothing():
    registered = "assert 'bipedbench/Atlas-mujoco-v2' in gymnasium.registry"
    loaded = _modules_after(f"import bipedbench, gymnasium; {registered}")
    assert not loaded & ROBOT_MODULES
    assert not {m for m in loaded if m.startswith("bipedbench.envs")}
    assert not loaded & {"torch", "mujoco", "pybullet", "dm_control"}


def test_import_agents_pulls_in_no_env_and_no_robot():
    loaded = _modules_after("import bipedbench.agents")
    assert "bipedbench.agents.atd3_rnn" in loaded
    assert not {m for m in loaded if m.startswith("bipedbench.envs")}
    assert not loaded & ROBOT_MODULES
    assert not loaded & {"mujoco", "pybullet", "dm_control"}


def test_every_version_has_its_robot_s_registered_episode_length():
    from bipedbench.robots.registry import ROBOTS

    for name in ROBOTS.names():
        spec = ROBOTS.get(name)
        for version in spec.versions:
            assert spec.model(version).task.max_episode_steps == spec.max_episode_steps
