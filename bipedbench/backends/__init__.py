"""Simulator backends. Each module here holds simulator code only.

Backends are registered by name with a factory that imports the simulator lazily, so
``import bipedbench`` does not load every physics engine. Third-party backends call
``BACKENDS.register(name, factory)`` where ``factory(robot, settings) -> Backend``;
``settings`` names a simulator settings preset (``"bipedbench"``, ``"roboschool"``) that the
backend maps onto its own parameters, or rejects with a ``ValueError``.
"""

from __future__ import annotations

from collections.abc import Callable

from bipedbench.interface import Backend
from bipedbench.registry import Registry
from bipedbench.robots.description import RobotDescription

BackendFactory = Callable[[RobotDescription, str], Backend]

BACKENDS: Registry[BackendFactory] = Registry("backend")


def _pybullet(robot: RobotDescription, settings: str) -> Backend:
    from bipedbench.backends.pybullet_backend import PyBulletBackend

    return PyBulletBackend(robot, settings)


def _mujoco(robot: RobotDescription, settings: str) -> Backend:
    from bipedbench.backends.mujoco_backend import MujocoBackend

    return MujocoBackend(robot, settings)


BACKENDS.register("pybullet", _pybullet)
BACKENDS.register("mujoco", _mujoco)


def make_backend(name: str, robot: RobotDescription, settings: str = "bipedbench") -> Backend:
    """Builds backend ``name`` for ``robot`` with the simulator settings preset ``settings``;
    unknown names raise ``ValueError``."""
    return BACKENDS.get(name)(robot, settings)
