"""What one version of a robot's task is: a description, task constants, simulator settings."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

__all__ = ["ACTION_DIM", "SIM_SETTINGS", "RobotModel", "WalkTaskConfig"]

from bipedbench.rewards.default import DefaultRewardParams
from bipedbench.robots.description import SIM_SETTINGS, RobotDescription

#: Six sagittal joints: the action and the joint part of the observation.
ACTION_DIM = 6


@dataclass(frozen=True)
class WalkTaskConfig:
    """Per-robot constants of the task.

    Attributes:
        reward: constants of the default reward r^d.
        reset_noise: each joint starts at ``reset_joint_pos`` + uniform(−noise, noise), rad.
        reset_joint_pos: (6,) nominal joint angles at reset, canonical order, rad.
        target_distance: the walk target lies this far ahead along +x, m.
        max_episode_steps: episodes are truncated after this many control steps.
        progress_sites: names of description sites whose mean x, y is the robot's position
            for the progress potential and the angle to the target (Roboschool's mean over
            the robot's "parts"); empty: the root frame's origin.
        contacts_observed_late: ``obs[20:22]`` holds the previous step's foot contacts
            (zeros at reset and after the first step), as Roboschool computes them after
            the observation; ``info["foot_contacts"]`` is always the current step's.
        joint_signs: (6,) per joint, ±1: the action's and the observed joint's sign
            relative to the description's flexion-positive convention (−1 where a model's
            stock convention is the opposite, e.g. Roboschool's knee).
        leg_length: hip-to-sole length of a straight leg, m; with the episode's duration it
            sets the thresholds of the ``walks`` verdict (:mod:`bipedbench.analysis.walking`).
        observation: how the 22 entries are scaled (``WalkTask``'s docstring):
            ``"roboschool"`` (every robot but Atlas-v2) or ``"webots"`` (the authors'
            gym_webots: pitch and roll / π, the speeds in their order, zeros for the target
            angle, their joint normalisation and speed).
        joint_obs_norm: (6,) per joint (offset, scale), rad: the observed normalised angle
            is (q − offset) / scale, in the description's signs; ``None``: over the joint's
            range, 2 (q − mid) / width.
    """

    reward: DefaultRewardParams
    reset_noise: float = 0.1
    reset_joint_pos: tuple[float, ...] = (0.0,) * 6
    target_distance: float = 1000.0
    max_episode_steps: int = 1000
    progress_sites: tuple[str, ...] = ()
    contacts_observed_late: bool = False
    joint_signs: tuple[float, ...] = (1.0,) * 6
    leg_length: float = 1.01
    observation: Literal["roboschool", "webots"] = "roboschool"
    joint_obs_norm: tuple[tuple[float, float], ...] | None = None

    def __post_init__(self) -> None:
        if self.observation not in ("roboschool", "webots"):
            raise ValueError(
                f"observation must be 'roboschool' or 'webots', got {self.observation!r}"
            )
        if self.joint_obs_norm is not None and (
            len(self.joint_obs_norm) != ACTION_DIM or any(s == 0 for _, s in self.joint_obs_norm)
        ):
            raise ValueError("joint_obs_norm must be six (offset, non-zero scale) pairs")
        if len(self.joint_signs) != ACTION_DIM or any(
            s not in (-1.0, 1.0) for s in self.joint_signs
        ):
            raise ValueError(f"joint_signs must be six values of ±1, got {self.joint_signs}")


@dataclass(frozen=True)
class RobotModel:
    """One version of a robot with its env kwargs applied: what an env is built from.

    Attributes:
        description: bodies, joints, actuators, feet, sites.
        task: alive threshold, reset pose and noise, reward constants, progress sites.
        sim_settings: the simulator settings preset each backend applies
            (:data:`SIM_SETTINGS`): ``"bipedbench"``, ``"roboschool"`` for PyBullet's
            settings as pybullet_envs sets them, ``"roboschool-mjcf"``: those, and the
            robot built by PyBullet's MJCF importer (Walker2d v2), or ``"webots"`` for
            servo-driven robots (Atlas v1: 20 solver iterations on PyBullet), ``"webots-soft"``
            for Atlas v2 (the same without PyBullet's warm starting).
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
