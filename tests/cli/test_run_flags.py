"""One shape per setting: the ``run`` flags that map onto run config fields are generated from
the config dataclasses, and every one of them is an option of ``bipedbench run``."""

from __future__ import annotations

import dataclasses

import typer

from bipedbench.backends.mujoco_backend import SETTINGS as MUJOCO_SETTINGS
from bipedbench.backends.pybullet_settings import SETTINGS as PYBULLET_SETTINGS
from bipedbench.cli import app
from bipedbench.cli.train import _BOOL_FIELDS, _RUN_FLAG_FIELDS, run_flag_overrides
from bipedbench.robots.description import SIM_SETTINGS
from bipedbench.training.config import EnvConfig, RunConfig, TrainConfig


def _run_options() -> set[str]:
    run = typer.main.get_command(app).commands["run"]
    return {opt for param in run.params for opt in param.opts if opt.startswith("--")}


def test_every_config_flag_is_a_run_option_and_every_field_has_one():
    options = _run_options()
    assert set(_RUN_FLAG_FIELDS) <= options, set(_RUN_FLAG_FIELDS) - options
    paths = set(_RUN_FLAG_FIELDS.values())
    for f in dataclasses.fields(TrainConfig):
        assert f"train.{f.name}" in paths
    for f in dataclasses.fields(EnvConfig):
        assert f"env.{f.name}" in paths
    for f in dataclasses.fields(RunConfig):
        assert f.name in paths or f.name in ("agent_config", "train", "env")
    assert {"train.log_rerun", "train.tensorboard", "train.q_error",
                            "flush_denormal"} == _BOOL_FIELDS  # fmt: skip


def test_run_args_become_config_overrides_through_the_generated_table():
    overrides = run_flag_overrides(
        ["--env-version", "v2", "--eval-every=500", "--no-flush-denormal", "--hidden-sizes", "8,8"]
    )
    assert overrides == {"env.version": "v2", "train.eval_every": "500",
                         "flush_denormal": False, "agent_config.hidden_sizes": "8,8"}  # fmt: skip


def test_the_simulator_settings_names_are_one_list():
    assert tuple(PYBULLET_SETTINGS) == SIM_SETTINGS
    assert tuple(MUJOCO_SETTINGS) == SIM_SETTINGS
