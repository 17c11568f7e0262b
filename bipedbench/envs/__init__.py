"""The Gymnasium env, written once for every robot and backend, and what it is built from:
``biped_env.py`` (``BipedEnv``, the env ids and their registration), ``task.py``
(observation, default reward, termination from a backend's state), ``perturbations.py``,
and ``wrappers.py`` (the gait reward for other libraries). The Roboschool parity harness lives
beside its benchmark (``benchmarks/lib/roboschool_parity.py``)."""

from bipedbench.envs.biped_env import (
    BipedEnv,
    EnvSnapshot,
    env_id,
    make,
    register_envs,
    registered_env_ids,
    validate_action,
)

__all__ = [
    "BipedEnv",
    "EnvSnapshot",
    "env_id",
    "make",
    "register_envs",
    "registered_env_ids",
    "validate_action",
]
