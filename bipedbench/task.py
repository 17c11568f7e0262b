"""The walking task, written once for every robot and every backend.

Turns a backend's :class:`~bipedbench.interface.BipedState` into the 22-dimensional
observation (SPEC §1, the Roboschool locomotor layout), the default reward r^d and the
termination rule.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from bipedbench.interface import BipedState
from bipedbench.rewards.default import DEFAULT_TERMS, DefaultRewardParams, default_reward_terms
from bipedbench.robots.description import range_mid_half

OBS_DIM = 22
ACTION_DIM = 6
OBS_CLIP = 5.0


@dataclass(frozen=True)
class WalkTaskConfig:
    """Per-robot constants of the task.

    Attributes:
        reward: constants of the default reward r^d.
        reset_noise: each joint starts at ``reset_joint_pos`` + uniform(−noise, noise), rad.
        reset_joint_pos: (6,) nominal joint angles at reset, canonical order, rad.
        target_distance: the walk target lies this far ahead along +x, m.
        max_episode_steps: episodes are truncated after this many control steps.
    """

    reward: DefaultRewardParams
    reset_noise: float = 0.1
    reset_joint_pos: tuple[float, ...] = (0.0,) * 6
    target_distance: float = 1000.0
    max_episode_steps: int = 1000


@dataclass
class WalkTask:
    """Observation, reward and termination from the backend state.

    Args:
        config: the robot's task constants.
        joint_ranges: (6, 2) joint ranges (canonical order), for normalising angles.
        control_dt: control step, s (the progress term divides by it).

    Attributes:
        z0: torso height at reset (episode state).
        potential: the progress potential at the last step (episode state).
    """

    config: WalkTaskConfig
    joint_ranges: np.ndarray
    control_dt: float
    _mid: np.ndarray = field(init=False, repr=False)
    _half_range: np.ndarray = field(init=False, repr=False)
    z0: float = field(init=False, default=0.0)
    potential: float = field(init=False, default=0.0)

    def __post_init__(self) -> None:
        self._mid, self._half_range = range_mid_half(self.joint_ranges)

    def sample_reset_pose(self, rng: np.random.Generator) -> np.ndarray:
        """Initial joint angles (6,): the nominal pose plus uniform noise."""
        noise = self.config.reset_noise
        return np.asarray(self.config.reset_joint_pos) + rng.uniform(-noise, noise, ACTION_DIM)

    def reset(self, state: BipedState) -> np.ndarray:
        """Starts an episode from ``state``; returns the first observation."""
        self.z0 = float(state.torso_pos[2])
        self.potential = self._potential_of(state)
        return self.observation(state)

    def normalised_joint_pos(self, state: BipedState) -> np.ndarray:
        """Joint angles mapped to [-1, 1] over their ranges: 2(q − mid)/range."""
        return (state.joint_pos - self._mid) / self._half_range

    def action_to_joint_target(self, action: np.ndarray) -> np.ndarray:
        """The inverse of :meth:`normalised_joint_pos` (for position-controlled robots)."""
        return self._mid + action * self._half_range

    def observation(self, state: BipedState) -> np.ndarray:
        """The 22-dim observation of SPEC §1, clipped to ±5, float32 (NaN stays NaN)."""
        return self._observation(state, self.normalised_joint_pos(state), 0.1 * state.joint_vel)

    def step(self, state: BipedState, action: np.ndarray) -> tuple[np.ndarray, tuple[float, ...]]:
        """Observation and r^d terms for the step that led to ``state``.

        Advances the progress potential, so call it once per environment step.
        """
        joint_pos_norm = self.normalised_joint_pos(state)
        joint_speed = 0.1 * state.joint_vel  # Roboschool's observed joint speed
        potential = self._potential_of(state)
        progress = potential - self.potential
        self.potential = potential
        terms = default_reward_terms(
            height=float(state.torso_pos[2]),
            pitch=float(state.torso_rpy[1]),
            progress=progress,
            action=action,
            joint_speed_obs=joint_speed,
            joint_pos_norm=joint_pos_norm,
            feet_other_contacts=int(state.foot_other_contact.sum()),
            params=self.config.reward,
        )
        return self._observation(state, joint_pos_norm, joint_speed), terms

    def _observation(
        self, state: BipedState, joint_pos_norm: np.ndarray, joint_speed: np.ndarray
    ) -> np.ndarray:
        x, y, z = state.torso_pos
        roll, pitch, yaw = state.torso_rpy
        target_angle = math.atan2(-y, self.config.target_distance - x) - yaw
        c, s = math.cos(yaw), math.sin(yaw)
        vx, vy, vz = state.torso_lin_vel
        obs = np.empty(OBS_DIM, dtype=np.float32)
        obs[:8] = (
            z - self.z0,
            math.sin(target_angle),
            math.cos(target_angle),
            # Velocity rotated into the torso's yaw frame.
            0.3 * (c * vx + s * vy),
            0.3 * (-s * vx + c * vy),
            0.3 * vz,
            roll,
            pitch,
        )
        obs[8:20:2] = joint_pos_norm
        obs[9:20:2] = joint_speed
        obs[20:22] = state.foot_contact
        # minimum/maximum rather than np.clip: the same result, a third of the overhead.
        return np.minimum(np.maximum(obs, -OBS_CLIP, out=obs), OBS_CLIP, out=obs)

    @staticmethod
    def terminated(terms: tuple[float, ...]) -> bool:
        """Roboschool's rule: the episode ends when the alive bonus is negative."""
        return terms[DEFAULT_TERMS.index("alive")] < 0

    def _potential_of(self, state: BipedState) -> float:
        x, y = state.torso_pos[0], state.torso_pos[1]
        return -math.hypot(self.config.target_distance - x, y) / self.control_dt
