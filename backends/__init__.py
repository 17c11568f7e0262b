"""Simulator backends. Each module here holds simulator code only.

Backends are registered by name with a factory that imports the simulator lazily, so
``import bipedbench`` does not load every physics engine. Third-party backends call
``BACKENDS.register(name, factory)`` where ``factory(robot) -> Backend``.
"""

from __future__ import annotations

from collections.abc import Callable

from bipedbench.interface import Backend
from bipedbench.registry import Registry
from bipedbench.robots.description import RobotDescription

BackendFactory = Callable[[RobotDescription], Backend]

BACKENDS: Registry[BackendFactory] = Registry("backend")


def _pybullet(robot: RobotDescription) -> Backend:
    from bipedbench.backends.pybullet_backend import PyBulletBackend

    return PyBulletBackend(robot)


def _mujoco(robot: RobotDescription) -> Backend:
    from bipedbench.backends.mujoco_backend import MujocoBackend

    return MujocoBackend(robot)


BACKENDS.register("pybullet", _pybullet)
BACKENDS.register("mujoco", _mujoco)


def make_backend(name: str, robot: RobotDescription) -> Backend:
    """Builds backend ``name`` for ``robot``; unknown names raise ``ValueError``."""
    return BACKENDS.get(name)(robot)
