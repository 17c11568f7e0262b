"""The package's folders are its layers: every folder is in the README's architecture table,
and the flat module names of earlier releases still import their modules."""

from __future__ import annotations

import importlib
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
def test_an_old_module_name_imports_the_module_it_moved_to(old):
    assert importlib.import_module(old) is importlib.import_module(bipedbench.MOVED[old])


def test_the_documented_public_names_still_import():
    from bipedbench.rerun_log import log_rollout
    from bipedbench.rollouts.rerun_log import log_rollout as moved
    from bipedbench.wrappers import GaitReward

    assert log_rollout is moved
    assert GaitReward.__module__ == "bipedbench.envs.wrappers"
