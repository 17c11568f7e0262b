"""What one version of a robot's task is: a description, task constants, simulator settings."""

from __future__ import annotations

from dataclasses import dataclass

from bipedbench.robots.description import RobotDescription
from bipedbench.task import WalkTaskConfig

#: Simulator settings presets every backend knows (see each backend's docstring).
SIM_SETTINGS: tuple[str, ...] = ("bipedbench", "roboschool", "roboschool-mjcf")


@dataclass(frozen=True)
class RobotModel:
    """One version of a robot with its env kwargs applied: what an env is built from.

    Attributes:
        description: bodies, joints, actuators, feet, sites.
        task: alive threshold, reset pose and noise, reward constants, progress sites.
        sim_settings: the simulator settings preset each backend applies
            (:data:`SIM_SETTINGS`): ``"bipedbench"``, ``"roboschool"`` for PyBullet's
            settings as pybullet_envs sets them, or ``"roboschool-mjcf"``: those, and the
            robot built by PyBullet's MJCF importer (Walker2d v2).
    """

    description: RobotDescription
    task: WalkTaskConfig
    sim_settings: str = "bipedbench"

    def __post_init__(self) -> None:
        if self.sim_settings not in SIM_SETTINGS:
            raise ValueError(
                f"sim_settings must be one of {SIM_SETTINGS}, got {self.sim_settings!r}"
            )
        self.description.site_index(self.task.progress_sites)  # every named site exists
