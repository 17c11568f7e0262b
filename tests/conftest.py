"""Shared fixtures: real simulators, no mocks."""

from __future__ import annotations

from pathlib import Path

import gymnasium as gym
import pytest

import bipedbench

SHARED = Path(__file__).resolve().parents[2] / "shared"
BACKEND_NAMES = ("mujoco", "pybullet")
WALKER_IDS = [bipedbench.env_id("walker2d", b) for b in BACKEND_NAMES]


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
