"""render_mode="rgb_array" on both simulators and both robots, headless."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import bipedbench
from tests.conftest import BACKEND_NAMES

IDS = [bipedbench.env_id(r, b) for r in ("walker2d", "atlas") for b in BACKEND_NAMES]


@pytest.mark.parametrize("env_id", IDS)
def test_rgb_array_frames_show_the_robot(env_id):
    env = gym.make(env_id, render_mode="rgb_array")
    assert env.metadata["render_modes"] == ["rgb_array"]
    assert env.metadata["render_fps"] == round(1 / env.unwrapped.dt)
    env.reset(seed=0)
    frame = env.render()
    assert frame.shape == (480, 640, 3) and frame.dtype == np.uint8
    # The robot stands in the middle column of the picture, against floor and sky.
    middle, edge = frame[:, 300:340].astype(float), frame[:, :40].astype(float)
    assert np.abs(middle - edge).mean() > 2.0
    for _ in range(5):
        env.step(env.action_space.sample())
    assert not np.array_equal(env.render(), frame), "the picture follows the state"
    env.close()


def test_no_render_mode_renders_nothing_and_bad_modes_are_refused():
    env = gym.make("bipedbench/Walker2d-mujoco-v1")
    env.reset(seed=0)
    assert env.unwrapped.render() is None
    env.close()
    with pytest.raises(ValueError, match="render_mode must be None or one of rgb_array"):
        bipedbench.BipedEnv("walker2d", "mujoco", "v1", render_mode="human")
