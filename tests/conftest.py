"""Shared fixtures: real simulators, no mocks; one torch thread (CI has 2 cores, often shared)."""

from __future__ import annotations

import ctypes.util
import os

# What importing bipedbench's MuJoCo backend does, done before any test can import mujoco
# another way (gymnasium's own MuJoCo envs): mujoco picks its GL backend once, at import.
if not os.environ.get("DISPLAY") and "MUJOCO_GL" not in os.environ:
    os.environ["MUJOCO_GL"] = "egl" if ctypes.util.find_library("EGL") else "disable"

from pathlib import Path

import gymnasium as gym
import pytest
import torch
from typer.testing import CliRunner

import bipedbench
from bipedbench.cli import app
from bipedbench.robots.registry import ROBOTS

BACKEND_NAMES = ("mujoco", "pybullet")
WALKER_VERSIONS = tuple(sorted(ROBOTS.get("walker2d").versions))
#: Every released Walker2d id (each version on each backend): the env tests cover them all.
WALKER_IDS = [bipedbench.env_id("walker2d", b, v) for v in WALKER_VERSIONS for b in BACKEND_NAMES]


@pytest.fixture
def make_env():
    """``make_env(id)`` → a ``gymnasium.make`` env, closed after the test."""
    envs = []

    def _make(env_id: str, **kwargs):
        env = gym.make(env_id, **kwargs)
        envs.append(env)
        return env

    yield _make
    for env in envs:
        env.close()


@pytest.fixture(autouse=True, scope="session")
def _one_thread() -> None:
    torch.set_num_threads(1)


#: A tiny TD3 run's flags (8-unit nets, 2 evaluation episodes, one thread).
SMALL = ["--agent", "td3", "--hidden-sizes", "8,8", "--eval-episodes", "2", "--threads", "1"]


def train(out: Path, seed: int, steps: int = 300, backend: str = "mujoco") -> Path:
    """A tiny finished TD3 run in ``out`` (Walker2d on ``backend``), through the CLI."""
    args = ["run", "--backend", backend, *SMALL, "--seed", str(seed), "--steps", str(steps)]
    args += ["--start-steps", "150", "--eval-every", "150", "--no-progress", "--out", str(out)]
    result = CliRunner().invoke(app, args)
    assert result.exit_code == 0, result.output
    return out
