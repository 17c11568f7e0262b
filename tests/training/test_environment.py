"""Making a run's env: a version chosen on purpose is made without Gymnasium's upgrade notice."""

from __future__ import annotations

import warnings

import gymnasium as gym

from bipedbench.training.config import EnvConfig
from bipedbench.training.environment import make_env


def _upgrade_notices(make) -> list[str]:
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        make().close()
    return [str(w.message) for w in caught if "is out of date" in str(w.message)]


def test_a_recorded_older_version_is_made_quietly():
    # Gymnasium itself tells of the newer Walker2d version (what the board build printed) ...
    assert _upgrade_notices(lambda: gym.make("bipedbench/Walker2d-mujoco-v1"))
    # ... which a run's recorded env, or a board table, names on purpose.
    config = EnvConfig(robot="walker2d", backend="mujoco", version="v1")
    assert _upgrade_notices(lambda: make_env(config)) == []
