"""An env as a careful user meets it: closed envs refuse to step, PyBullet servers are
released and never copied, env kwargs cannot contradict the id, stepping past termination
warns once."""

from __future__ import annotations

import pytest


@pytest.mark.parametrize("backend", ["mujoco", "pybullet"])
def test_an_env_used_after_close_is_a_clear_error(backend):
    import gymnasium as gym
    import numpy as np

    env = gym.make(f"bipedbench/Walker2d-{backend}-v1")
    env.reset(seed=0)
    env.close()
    env.close()  # idempotent
    with pytest.raises(RuntimeError, match="this env is closed"):
        env.reset(seed=0)
    with pytest.raises(RuntimeError, match="this env is closed"):
        env.unwrapped.step(np.zeros(6))


def test_pybullet_envs_release_their_server_and_refuse_to_be_copied():
    import copy
    import gc
    import pickle

    import gymnasium as gym
    import pybullet

    ids = []
    for _ in range(5):
        env = gym.make("bipedbench/Walker2d-pybullet-v1")
        env.reset(seed=0)
        ids.append(env.unwrapped.backend.client.id)
        del env  # dropped without close()
    gc.collect()
    assert not any(pybullet.getConnectionInfo(physicsClientId=i)["isConnected"] for i in ids)
    env = gym.make("bipedbench/Walker2d-pybullet-v1")
    env.reset(seed=0)
    with pytest.raises(TypeError, match="cannot be copied"):
        copy.deepcopy(env)
    with pytest.raises(TypeError, match="cannot be pickled"):
        pickle.dumps(env)
    env.step(env.action_space.sample())  # the original still works
    env.close()


def test_env_kwargs_cannot_contradict_the_id():
    import gymnasium as gym

    with pytest.raises(
        ValueError, match=r"is robot 'walker2d'; it cannot be made with robot='atlas'"
    ):
        gym.make("bipedbench/Walker2d-mujoco-v1", robot="atlas")
    with pytest.raises(ValueError, match="is backend 'mujoco'"):
        gym.make("bipedbench/Walker2d-mujoco-v1", backend="pybullet")
    gym.make("bipedbench/Walker2d-mujoco-v1", robot="walker2d").close()  # agreeing is fine


def test_stepping_after_termination_warns_once():
    import warnings

    import gymnasium as gym
    import numpy as np

    env = gym.make("bipedbench/Walker2d-mujoco-v1").unwrapped
    env.reset(seed=0)
    term = False
    while not term:
        _, _, term, _, _ = env.step(np.zeros(6))
    with pytest.warns(UserWarning, match="after the episode terminated"):
        env.step(np.zeros(6))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        env.step(np.zeros(6))  # once per episode
        env.reset(seed=1)
        env.step(np.zeros(6))
    env.close()
