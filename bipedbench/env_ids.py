"""The env ids ``bipedbench/<Robot>-<backend>-<version>`` and their Gymnasium registration.

Registering builds nothing: each id names its entry point by string
(``bipedbench.envs.biped_env:make``) and its episode length from the robot's registry entry,
so ``import bipedbench`` imports neither the env code, nor a robot module, nor a simulator;
``gymnasium.make`` builds the model.
"""

from __future__ import annotations

import gymnasium as gym

from bipedbench.backends import BACKENDS
from bipedbench.robots.registry import ROBOTS

ENTRY_POINT = "bipedbench.envs.biped_env:make"


def env_id(robot: str, backend: str, version: str | None = None) -> str:
    """The Gymnasium id of ``robot`` on ``backend`` at ``version`` (default: the robot's
    latest); unknown names raise ``ValueError``."""
    spec = ROBOTS.get(robot)
    BACKENDS.get(backend)
    version = version or spec.latest
    if version not in spec.versions:
        known = ", ".join(sorted(spec.versions))
        raise ValueError(f"{spec.env_name} has no version {version!r}; known: {known}")
    return f"bipedbench/{spec.env_name}-{backend}-{version}"


def registered_env_ids() -> list[str]:
    """Every bipedbench env id, sorted."""
    return sorted(
        env_id(r, b, v)
        for r in ROBOTS.names()
        for v in ROBOTS.get(r).versions
        for b in BACKENDS.names()
    )


def register_envs() -> None:
    """Registers every robot × backend × version id with Gymnasium (idempotent)."""
    for robot in ROBOTS.names():
        spec = ROBOTS.get(robot)
        for version in spec.versions:
            for backend in BACKENDS.names():
                eid = env_id(robot, backend, version)
                if eid in gym.registry:
                    continue
                gym.register(
                    id=eid,
                    entry_point=ENTRY_POINT,
                    kwargs={
                        "registered": (robot, backend, version),
                        "robot": robot,
                        "backend": backend,
                        "version": version,
                    },
                    max_episode_steps=spec.max_episode_steps,
                )
