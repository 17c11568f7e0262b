"""The walking task, written once for every robot and every backend.

Turns a backend's :class:`~bipedbench.interface.BipedState` into the 22-dimensional
observation (the Roboschool locomotor layout; BipedEnv's docstring), the default reward r^d and the
termination rule.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from bipedbench.interface import BipedState
from bipedbench.rewards.default import DEFAULT_TERMS, default_reward_terms
from bipedbench.robots.description import range_mid_half
from bipedbench.robots.model import ACTION_DIM, WalkTaskConfig

OBS_DIM = 22
OBS_CLIP = 5.0


@dataclass
class WalkTask:
    """Observation, reward and termination from the backend state.

    Args:
        config: the robot's task constants.
        joint_ranges: (6, 2) joint ranges (canonical order), for normalising angles.
        control_dt: control step, s (the progress term divides by it).
        progress_site_index: rows of ``BipedState.site_pos`` named by
            ``config.progress_sites`` (``RobotDescription.site_index``); ``None`` when the
            config names none.
        torque_limits: (6,) the actuators' torque limits, N m (the Webots electricity's
            τ_max; needed only by it).

    Attributes:
        z0: torso height at reset (episode state).
        potential: the progress potential at the last step (episode state).
        observed_contacts: (2,) the contacts ``obs[20:22]`` shows next (episode state of
            ``contacts_observed_late``).
    """

    config: WalkTaskConfig
    joint_ranges: np.ndarray
    control_dt: float
    progress_site_index: np.ndarray | None = None
    torque_limits: tuple[float, ...] | None = None
    _mid: np.ndarray = field(init=False, repr=False)
    _half_range: np.ndarray = field(init=False, repr=False)
    _signs: np.ndarray | None = field(init=False, repr=False)
    _webots_effort: np.ndarray | None = field(init=False, repr=False)
    _webots_speed: np.ndarray = field(init=False, repr=False)
    _webots_obs: bool = field(init=False, repr=False)
    z0: float = field(init=False, default=0.0)
    potential: float = field(init=False, default=0.0)
    observed_contacts: np.ndarray = field(init=False, default_factory=lambda: np.zeros(2))

    def __post_init__(self) -> None:
        self._mid, self._half_range = range_mid_half(self.joint_ranges)
        if self.config.joint_obs_norm is not None:  # the observed normalisation (Atlas-v2)
            norm = np.asarray(self.config.joint_obs_norm, dtype=float)
            self._mid, self._half_range = norm[:, 0].copy(), norm[:, 1].copy()
        self._webots_obs = self.config.observation == "webots"
        self._webots_effort = None
        # q̇ · (0.5 dt / scale): the authors' joint speed, its factor once, not every step
        self._webots_speed = 0.5 * self.control_dt / self._half_range
        if self.config.reward.electricity == "webots":
            if self.torque_limits is None:
                raise ValueError("the Webots electricity needs the actuators' torque_limits")
            self._webots_effort = 1.0 / np.asarray(self.torque_limits, dtype=float)
        if bool(self.config.progress_sites) != (self.progress_site_index is not None):
            raise ValueError("progress_site_index must be given exactly when progress_sites is")
        signs = np.asarray(self.config.joint_signs, dtype=float)
        self._signs = None if (signs == 1.0).all() else signs

    def action_signs(self, action: np.ndarray) -> np.ndarray:
        """The action in the description's convention (``joint_signs`` applied)."""
        return action if self._signs is None else action * self._signs

    def sample_reset_pose(self, rng: np.random.Generator) -> np.ndarray:
        """Initial joint angles (6,): the nominal pose plus uniform noise."""
        noise = self.config.reset_noise
        return np.asarray(self.config.reset_joint_pos) + rng.uniform(-noise, noise, ACTION_DIM)

    def reset(self, state: BipedState) -> np.ndarray:
        """Starts an episode from ``state``; returns the first observation."""
        self.z0 = float(state.torso_pos[2])
        self.potential = self._potential_of(self._position_xy(state))
        if self.config.contacts_observed_late:
            self.observed_contacts = np.zeros(2)
        return self.observation(state)

    def normalised_joint_pos(self, state: BipedState) -> np.ndarray:
        """Joint angles normalised as observed: 2(q − mid)/range over their ranges, or
        (q − offset)/scale with the config's ``joint_obs_norm``."""
        return (state.joint_pos - self._mid) / self._half_range

    def action_to_joint_target(self, action: np.ndarray) -> np.ndarray:
        """The inverse of :meth:`normalised_joint_pos` (the joint angles an observation
        shows; for robots observed over their ranges, the targets of position actions)."""
        return self._mid + action * self._half_range

    def observation(self, state: BipedState) -> np.ndarray:
        """The 22-dim observation (the class docstring of ``BipedEnv``), clipped to ±5,
        float32 (NaN stays NaN). Does not advance the episode state."""
        joint_pos_norm, joint_speed = self._observed_joints(state)
        return self._observation(state, joint_pos_norm, joint_speed)

    def _observed_joints(self, state: BipedState) -> tuple[np.ndarray, np.ndarray]:
        """Normalised angles and the joint speed (Roboschool's 0.1·q̇, or the authors'
        0.5 · dt · q̇ / scale: half the normalised angle's change over a step), with
        ``joint_signs``."""
        joint_pos_norm = self.normalised_joint_pos(state)
        if self._webots_obs:
            joint_speed = state.joint_vel * self._webots_speed
        else:
            joint_speed = 0.1 * state.joint_vel
        if self._signs is not None:
            return joint_pos_norm * self._signs, joint_speed * self._signs
        return joint_pos_norm, joint_speed

    def step(self, state: BipedState, action: np.ndarray) -> tuple[np.ndarray, tuple[float, ...]]:
        """Observation and r^d terms for the step that led to ``state``.

        Advances the progress potential, so call it once per environment step.
        """
        joint_pos_norm, joint_speed = self._observed_joints(state)
        xy = self._position_xy(state)  # once: the potential and the target angle share it
        potential = self._potential_of(xy)
        progress = potential - self.potential
        self.potential = potential
        if self._webots_effort is None:
            effort, effort_speed = action, joint_speed
        else:  # the authors' Webots electricity (DefaultRewardParams.electricity)
            effort = state.joint_torque * self._webots_effort
            effort_speed = state.joint_vel * self._webots_speed
        terms = default_reward_terms(
            height=float(state.torso_pos[2]),
            pitch=float(state.torso_rpy[1]),
            progress=progress,
            effort=effort,
            joint_speed=effort_speed,
            joint_pos_norm=joint_pos_norm,
            feet_other_contacts=int(state.foot_other_contact.sum()),
            params=self.config.reward,
        )
        obs = self._observation(state, joint_pos_norm, joint_speed, xy)
        if self.config.contacts_observed_late:
            self.observed_contacts = state.foot_contact.astype(float)
        return obs, terms

    def _observation(
        self,
        state: BipedState,
        joint_pos_norm: np.ndarray,
        joint_speed: np.ndarray,
        xy: tuple[float, float] | None = None,
    ) -> np.ndarray:
        x, y = self._position_xy(state) if xy is None else xy
        z = state.torso_pos[2]
        roll, pitch, yaw = state.torso_rpy
        target_angle = math.atan2(-y, self.config.target_distance - x) - yaw
        c, s = math.cos(yaw), math.sin(yaw)
        vx, vy, vz = state.torso_lin_vel
        obs = np.empty(OBS_DIM, dtype=np.float32)
        if self._webots_obs:
            # gym_webots: height, two zeros, 0.3 × (tangential, vertical, radial) speed,
            # roll / π, pitch / π
            obs[:8] = (
                z - self.z0,
                0.0,
                0.0,
                0.3 * (c * vx + s * vy),
                0.3 * vz,
                0.3 * (-s * vx + c * vy),
                roll / math.pi,
                pitch / math.pi,
            )
        else:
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
        obs[20:22] = (
            self.observed_contacts if self.config.contacts_observed_late else state.foot_contact
        )
        # minimum/maximum rather than np.clip: the same result, a third of the overhead.
        return np.minimum(np.maximum(obs, -OBS_CLIP, out=obs), OBS_CLIP, out=obs)

    @staticmethod
    def terminated(terms: tuple[float, ...]) -> bool:
        """Roboschool's rule: the episode ends when the alive bonus is negative."""
        return terms[DEFAULT_TERMS.index("alive")] < 0

    def _position_xy(self, state: BipedState) -> tuple[float, float]:
        """Where the robot is for the progress potential and the target angle."""
        if self.progress_site_index is None:
            return state.torso_pos[0], state.torso_pos[1]
        points = state.site_pos[self.progress_site_index]
        return float(points[:, 0].mean()), float(points[:, 1].mean())

    def _potential_of(self, xy: tuple[float, float]) -> float:
        """−(distance to the target) / dt at position ``xy``: its change per step is the
        progress term."""
        x, y = xy
        return -math.hypot(self.config.target_distance - x, y) / self.control_dt
