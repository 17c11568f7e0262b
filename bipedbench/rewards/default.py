"""The default reward r^d (Roboschool ``WalkerBaseBulletEnv.step``), from the state.

r^d = alive + progress + electricity + joints_at_limit + feet_collision.
Computed in core from :class:`~bipedbench.interface.BipedState`, so every backend and
every robot shares the same code.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

#: Names of the default reward's terms; ``info["reward_<name>"]`` carries each one.
DEFAULT_TERMS: tuple[str, ...] = (
    "alive",
    "progress",
    "electricity",
    "joints_at_limit",
    "feet_collision",
)


@dataclass(frozen=True)
class DefaultRewardParams:
    """Constants of r^d (Roboschool's, except where a robot overrides them).

    Attributes:
        alive_height: the torso is "alive" above this height (m) ...
        alive_max_pitch: ... and with |pitch| below this (rad).
        electricity_cost: weight of mean |effort · joint speed|.
        stall_torque_cost: weight of mean effort².
        joints_at_limit_cost: per joint with |normalised angle| > 0.99.
        feet_collision_cost: per foot touching something other than the floor.
        electricity: what "effort" and "joint speed" are. ``"roboschool"``: the clipped
            action and the observed joint speed 0.1·q̇ (Roboschool's; for torque control
            the action is the torque fraction). ``"webots"``: the motors' torque feedback
            as a fraction of their limits, τ/τ_max, and the authors' Webots joint speed,
            half the change of the normalised angle over the control step,
            0.5 · dt · q̇ / half-range (``code/webots/atlas_boom``'s ``gym_webots.py``).
    """

    alive_height: float
    alive_max_pitch: float = 1.0
    electricity_cost: float = -2.0
    stall_torque_cost: float = -0.1
    joints_at_limit_cost: float = -0.1
    feet_collision_cost: float = -1.0
    electricity: Literal["roboschool", "webots"] = "roboschool"

    def __post_init__(self) -> None:
        if self.electricity not in ("roboschool", "webots"):
            raise ValueError(
                f"electricity must be 'roboschool' or 'webots', got {self.electricity!r}"
            )


def alive_bonus(height: float, pitch: float, params: DefaultRewardParams) -> float:
    """+1 while the torso is high enough and upright enough, else −1 (ends the episode)."""
    return 1.0 if height > params.alive_height and abs(pitch) < params.alive_max_pitch else -1.0


def default_reward_terms(
    *,
    height: float,
    pitch: float,
    progress: float,
    effort: np.ndarray,
    joint_speed: np.ndarray,
    joint_pos_norm: np.ndarray,
    feet_other_contacts: int,
    params: DefaultRewardParams,
) -> tuple[float, float, float, float, float]:
    """The five terms of r^d, in the order of :data:`DEFAULT_TERMS`.

    Args:
        height: torso height, m.
        pitch: torso pitch, rad.
        progress: potential difference (m/s; the position it uses is the task's, see
            ``WalkTaskConfig.progress_sites``).
        effort: (6,) the motors' effort as ``params.electricity`` defines it (Roboschool:
            the clipped action; Webots: τ/τ_max).
        joint_speed: (6,) the joint speed of the electricity term (Roboschool: 0.1 · q̇,
            the observed joint speed; Webots: 0.5 · dt · q̇ / half-range).
        joint_pos_norm: (6,) joint angles normalised to [-1, 1] over their ranges.
        feet_other_contacts: number of feet touching something other than the floor.
    """
    alive = alive_bonus(height, pitch, params)
    n = len(effort)
    # sums / n rather than .mean(): this runs every step and numpy's mean is slow on 6 numbers
    electricity = (
        params.electricity_cost * float(np.abs(effort * joint_speed).sum())
        + params.stall_torque_cost * float(effort @ effort)
    ) / n
    at_limit = params.joints_at_limit_cost * int(np.count_nonzero(np.abs(joint_pos_norm) > 0.99))
    feet = params.feet_collision_cost * feet_other_contacts
    return alive, float(progress), electricity, at_limit, float(feet)
