"""PyBullet's control laws, one unit per actuator kind of the description.

Each law drives the joints of the actuators of its kind: it takes the control step's action
(:meth:`start`), commands the motors from the current state before every physics step
(:meth:`before_physics_step`) and reports the torque they applied over the last one
(:meth:`torque`). :func:`laws_for` picks the unit for each kind by the actuator's type
(:data:`LAWS`); a new kind is one class here and one entry there.
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np
import pybullet

from bipedbench.robots.description import (
    Actuator,
    PDActuator,
    RobotDescription,
    ServoActuator,
    TorqueActuator,
    range_mid_half,
)


class _Law:
    """What every law shares: its client, body, joints and their actuators."""

    #: Whether the command set before a ``stepSimulation`` holds through its internal
    #: substeps (only a fixed torque does: the ``"roboschool"`` settings step that way).
    holds_through_substeps: ClassVar[bool] = False

    def __init__(self, p: Any, body: int, joints: list[int], actuators: list[Actuator],
                 robot: RobotDescription) -> None:  # fmt: skip
        self.p, self.body, self.joints, self.actuators = p, body, joints, actuators
        ranges = np.array([robot.joint(a.joint).range for a in actuators])
        self.mid, self.half = range_mid_half(ranges)

    def joint_pos_vel(self) -> tuple[np.ndarray, np.ndarray]:
        states = self.p.getJointStates(self.body, self.joints)
        return np.array([s[0] for s in states]), np.array([s[1] for s in states])


class TorqueLaw(_Law):
    """``torque = action · max_torque`` (:class:`TorqueActuator`)."""

    holds_through_substeps = True

    def __init__(self, *args: Any) -> None:
        super().__init__(*args)
        self.max_torque = np.array([a.max_torque for a in self.actuators])
        self._torque = np.zeros(len(self.joints))

    def start(self, action: np.ndarray) -> None:
        self._torque = action * self.max_torque

    def before_physics_step(self) -> None:
        # Torques are cleared by each stepSimulation: set them every physics step.
        self.p.setJointMotorControlArray(
            self.body, self.joints, pybullet.TORQUE_CONTROL, forces=self._torque
        )

    def torque(self) -> np.ndarray:
        return self._torque


class PDLaw(_Law):
    """``τ = clip(kp (target − q) − kd q̇, ±effort)`` at every physics step (:class:`PDActuator`)."""

    def __init__(self, *args: Any) -> None:
        super().__init__(*args)
        self.kp = np.array([a.kp for a in self.actuators])
        self.kd = np.array([a.kd for a in self.actuators])
        self.effort = np.array([a.effort for a in self.actuators])
        self._target = self.mid.copy()
        self._torque = np.zeros(len(self.joints))

    def start(self, action: np.ndarray) -> None:
        self._target = self.mid + action * self.half

    def before_physics_step(self) -> None:
        q, qd = self.joint_pos_vel()
        self._torque = np.clip(
            self.kp * (self._target - q) - self.kd * qd, -self.effort, self.effort
        )
        self.p.setJointMotorControlArray(
            self.body, self.joints, pybullet.TORQUE_CONTROL, forces=self._torque
        )

    def torque(self) -> np.ndarray:
        return self._torque


class ServoLaw(_Law):
    """A Webots position motor (:class:`ServoActuator`): ODE's joint motor held at the
    commanded velocity ``clip(gain (target − q), ±max_velocity)``; PyBullet's velocity motor
    is the same solver constraint, with the torque limit as its force."""

    def __init__(self, *args: Any) -> None:
        super().__init__(*args)
        self.gain = np.array([a.gain for a in self.actuators])
        self.vmax = np.array([a.max_velocity for a in self.actuators])
        self.forces = [a.max_torque for a in self.actuators]
        self._target = self.mid.copy()

    def start(self, action: np.ndarray) -> None:
        self._target = self.mid + action * self.half

    def before_physics_step(self) -> None:
        q, _ = self.joint_pos_vel()
        velocity = np.clip(self.gain * (self._target - q), -self.vmax, self.vmax)
        self.p.setJointMotorControlArray(
            self.body,
            self.joints,
            pybullet.VELOCITY_CONTROL,
            targetVelocities=velocity.tolist(),
            forces=self.forces,
        )

    def torque(self) -> np.ndarray:
        # the motor torque the solver applied over the last physics step
        return np.array([s[3] for s in self.p.getJointStates(self.body, self.joints)])


class HeldServoLaw(ServoLaw):
    """A servo no action drives, holding its joint at 0 (``RobotDescription.held_servos``)."""

    def __init__(self, *args: Any) -> None:
        super().__init__(*args)
        self._target = np.zeros(len(self.joints))

    def start(self, action: np.ndarray) -> None:  # pragma: no cover - never given one
        raise TypeError("a held servo takes no action")

    def angles(self) -> np.ndarray:
        return self.joint_pos_vel()[0]


def held_laws(p: Any, body: int, joint_index: dict[str, int], robot: RobotDescription) -> list:
    """The law of ``robot``'s held servos (none: an empty list)."""
    if not robot.held_servos:
        return []
    joints = [joint_index[s.joint] for s in robot.held_servos]
    return [HeldServoLaw(p, body, joints, list(robot.held_servos), robot)]


#: Actuator type → the law that drives it.
LAWS: dict[type, type[_Law]] = {
    TorqueActuator: TorqueLaw,
    PDActuator: PDLaw,
    ServoActuator: ServoLaw,
}


def laws_for(
    p: Any, body: int, joints: list[int], robot: RobotDescription
) -> list[tuple[np.ndarray | None, _Law]]:
    """One law per actuator kind of ``robot``, each with the indices of its joints in the
    canonical order (``None`` when it drives all six, the common case: no indexing)."""
    kinds: dict[type, list[int]] = {}
    for i, act in enumerate(robot.actuators):
        kinds.setdefault(type(act), []).append(i)
    out = []
    for kind, index in kinds.items():
        try:
            law = LAWS[kind]
        except KeyError:
            raise TypeError(f"PyBullet has no control law for {kind.__name__}") from None
        acts = [robot.actuators[i] for i in index]
        law_joints = [joints[i] for i in index]
        rows = None if len(index) == len(robot.actuators) else np.array(index)
        out.append((rows, law(p, body, law_joints, acts, robot)))
    return out
