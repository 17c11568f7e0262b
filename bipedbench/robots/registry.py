"""The robot registry: name → description + task constants."""

from __future__ import annotations

from dataclasses import dataclass

from bipedbench.registry import Registry
from bipedbench.robots.description import RobotDescription
from bipedbench.task import WalkTaskConfig


@dataclass(frozen=True)
class RobotSpec:
    """A robot: its description and the constants of its walking task.

    Attributes:
        description: bodies, joints, actuators, feet.
        task: alive threshold, reset pose and noise, reward constants.
        env_name: the name used in env ids (``Walker2d`` → ``bipedbench/Walker2d-mujoco-v0``).
    """

    description: RobotDescription
    task: WalkTaskConfig
    env_name: str


ROBOTS: Registry[RobotSpec] = Registry("robot")


def _register_builtin() -> None:
    from bipedbench.robots.atlas import ATLAS, ATLAS_TASK
    from bipedbench.robots.walker2d import WALKER2D, WALKER2D_TASK

    ROBOTS.register("walker2d", RobotSpec(WALKER2D, WALKER2D_TASK, "Walker2d"))
    ROBOTS.register("atlas", RobotSpec(ATLAS, ATLAS_TASK, "Atlas"))


_register_builtin()
