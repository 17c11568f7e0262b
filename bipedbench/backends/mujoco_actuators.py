"""MuJoCo's control laws, one unit per actuator kind of the description.

Each law writes its actuators into the MJCF model (:meth:`add_to_model`), takes the control
step's action (:meth:`start`), and reports the torque its joints got (:meth:`torque`). A
law that needs commands from the state at every physics step (``per_physics_step``: the
servo) also gets :meth:`before_physics_step`, and :meth:`after_control_step` to read what the
solver applied. :data:`LAWS` picks the unit by the actuator's type; a new kind is one class
here and one entry there.
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np
from dm_control import mjcf

from bipedbench.robots.description import (
    Actuator,
    PDActuator,
    RobotDescription,
    ServoActuator,
    TorqueActuator,
    range_mid_half,
)

#: Rotational inertia of a servo's rotor, kg m²: the friction row's reaction (≤ the torque
#: limit) changes its velocity by less than 1e-6 rad/s per physics step.
ROTOR_INERTIA = 1e6


class _Law:
    """What every law shares: its actuators, their joints' state indices, their range."""

    #: Commands are set from the state before every physics step (else once per control
    #: step, and the physics steps run in one call).
    per_physics_step: ClassVar[bool] = False

    def __init__(self, physics: mjcf.Physics, actuators: list[Actuator],
                 robot: RobotDescription) -> None:  # fmt: skip
        self.m, self.d = physics.model.ptr, physics.data.ptr
        self.actuators = actuators
        named = physics.model
        joints = [named.name2id(a.joint, "joint") for a in actuators]
        self.qpos = np.array([self.m.jnt_qposadr[j] for j in joints])
        self.qvel = np.array([self.m.jnt_dofadr[j] for j in joints])
        ranges = np.array([robot.joint(a.joint).range for a in actuators])
        self.mid, self.half = range_mid_half(ranges)

    def before_physics_step(self) -> None:
        """Commands from the current state (laws with ``per_physics_step``)."""

    def after_control_step(self) -> None:
        """Reads what the solver applied over the last physics step."""

    def torque(self) -> np.ndarray:
        """The actuators' generalised force at each joint (gear included), N m."""
        return self.d.qfrc_actuator[self.qvel]

    def saved(self) -> np.ndarray:
        """What a snapshot keeps of the law beyond the simulator's state (per joint)."""
        return np.zeros(len(self.actuators))

    def restore(self, values: np.ndarray) -> None:
        """Back to :meth:`saved`'s ``values`` (a restore or, with zeros, a reset)."""


class TorqueLaw(_Law):
    """``torque = ctrl · max_torque``: a motor with the torque limit as its gear."""

    @staticmethod
    def add_to_model(root: mjcf.RootElement, robot: RobotDescription, act: Any) -> None:
        root.actuator.add(
            "motor",
            name=f"{act.joint}_motor",
            joint=act.joint,
            gear=[act.max_torque],
            ctrlrange=[-1.0, 1.0],
            ctrllimited=True,
        )

    def __init__(
        self, physics: mjcf.Physics, actuators: list[Actuator], robot: RobotDescription
    ) -> None:
        super().__init__(physics, actuators, robot)
        self.ctrl = np.array(
            [physics.model.name2id(f"{a.joint}_motor", "actuator") for a in actuators]
        )

    def start(self, action: np.ndarray) -> None:
        self.d.ctrl[self.ctrl] = action


class PDLaw(_Law):
    """MuJoCo's position actuator: ``clip(kp (target − q) − kv q̇, ±effort)``, the target
    mapped from the action over the joint's range."""

    @staticmethod
    def add_to_model(root: mjcf.RootElement, robot: RobotDescription, act: Any) -> None:
        lo, hi = robot.joint(act.joint).range
        root.actuator.add("position", name=f"{act.joint}_pd", joint=act.joint, kp=act.kp,
                          kv=act.kd, ctrlrange=[lo, hi], ctrllimited=True,
                          forcerange=[-act.effort, act.effort], forcelimited=True)  # fmt: skip

    def __init__(
        self, physics: mjcf.Physics, actuators: list[Actuator], robot: RobotDescription
    ) -> None:
        super().__init__(physics, actuators, robot)
        self.ctrl = np.array(
            [physics.model.name2id(f"{a.joint}_pd", "actuator") for a in actuators]
        )

    def start(self, action: np.ndarray) -> None:
        self.d.ctrl[self.ctrl] = self.mid + action * self.half


class ServoLaw(_Law):
    """A Webots position motor: the joint held at ``clip(gain (target − q), ±max_velocity)``
    by a force-bounded velocity constraint (:meth:`add_to_model`)."""

    per_physics_step = True

    @staticmethod
    def add_to_model(root: mjcf.RootElement, robot: RobotDescription, act: Any) -> None:
        """A velocity constraint with a force bound on ``act.joint``.

        Webots' ODE holds a position motor's commanded velocity as a constraint row of its
        solver, bounded by the motor's torque. MuJoCo's constraint with a force bound is
        friction loss, which holds a *relative* velocity at 0: here a fixed tendon couples the
        joint (coefficient 1) to a rotor, a hinge of its own on the world (coefficient −1)
        whose velocity the law sets to the commanded one at every physics step, with friction
        loss = the torque limit. The solver then holds joint velocity = command, jointly with
        the contacts, with at most the limit, and the rotor's inertia (:data:`ROTOR_INERTIA`,
        no geometry, nothing else attached) makes its reaction vanish. Softness: the friction
        row's time constant is two physics steps (MuJoCo's least), so a velocity error decays
        within ≈ 2 ms.
        """
        rotor = root.worldbody.add("body", name=f"{act.joint}_rotor", pos=[0.0, 0.0, -10.0])
        rotor.add("joint", name=f"{act.joint}_rotor", type="hinge", axis=[0.0, 1.0, 0.0])
        rotor.add("inertial", pos=[0.0, 0.0, 0.0], mass=1e-3, diaginertia=[ROTOR_INERTIA] * 3)
        tendon = root.tendon.add(
            "fixed",
            name=f"{act.joint}_servo",
            frictionloss=act.max_torque,
            solreffriction=[2 * robot.physics_dt, 1.0],
            solimpfriction=[0.99, 0.999, 0.001],
        )
        tendon.add("joint", joint=act.joint, coef=1.0)
        tendon.add("joint", joint=f"{act.joint}_rotor", coef=-1.0)

    def __init__(
        self, physics: mjcf.Physics, actuators: list[Actuator], robot: RobotDescription
    ) -> None:
        super().__init__(physics, actuators, robot)
        self.gain = np.array([a.gain for a in actuators])
        self.vmax = np.array([a.max_velocity for a in actuators])
        rotors = [physics.model.name2id(f"{a.joint}_rotor", "joint") for a in actuators]
        self.rotor_dofs = np.array([self.m.jnt_dofadr[j] for j in rotors])
        self.target = self.mid.copy()
        self.last_torque = np.zeros(len(actuators))

    def start(self, action: np.ndarray) -> None:
        self.target = self.mid + action * self.half

    def before_physics_step(self) -> None:
        d = self.d
        d.qvel[self.rotor_dofs] = np.clip(
            self.gain * (self.target - d.qpos[self.qpos]), -self.vmax, self.vmax
        )

    def after_control_step(self) -> None:
        # Each tendon's friction force acts on its joint with coefficient 1 and on its rotor,
        # which nothing else touches, with −1: the servo's torque is minus the rotor's
        # constraint force.
        self.last_torque = -self.d.qfrc_constraint[self.rotor_dofs]

    def torque(self) -> np.ndarray:
        return self.last_torque.copy()

    def saved(self) -> np.ndarray:
        return self.last_torque.copy()

    def restore(self, values: np.ndarray) -> None:
        self.last_torque = np.array(values, dtype=float)


class HeldServoLaw(ServoLaw):
    """A servo no action drives, holding its joint at 0 (``RobotDescription.held_servos``)."""

    def __init__(
        self, physics: mjcf.Physics, actuators: list[Actuator], robot: RobotDescription
    ) -> None:
        super().__init__(physics, actuators, robot)
        self.target = np.zeros(len(actuators))

    def start(self, action: np.ndarray) -> None:  # pragma: no cover - never given one
        raise TypeError("a held servo takes no action")

    def angles(self) -> np.ndarray:
        return self.d.qpos[self.qpos].copy()


def held_laws(physics: mjcf.Physics, robot: RobotDescription) -> list[_Law]:
    """The law of ``robot``'s held servos (none: an empty list)."""
    return [HeldServoLaw(physics, list(robot.held_servos), robot)] if robot.held_servos else []


#: Actuator type → the law that drives it.
LAWS: dict[type, type[_Law]] = {
    TorqueActuator: TorqueLaw,
    PDActuator: PDLaw,
    ServoActuator: ServoLaw,
}


def law_of(act: Actuator) -> type[_Law]:
    try:
        return LAWS[type(act)]
    except KeyError:
        raise TypeError(f"MuJoCo has no control law for {type(act).__name__}") from None


def laws_for(
    physics: mjcf.Physics, robot: RobotDescription
) -> list[tuple[np.ndarray | None, _Law]]:
    """One law per actuator kind of ``robot``, each with the indices of its joints in the
    canonical order (``None`` when it drives all six: no indexing)."""
    kinds: dict[type, list[int]] = {}
    for i, act in enumerate(robot.actuators):
        kinds.setdefault(law_of(act), []).append(i)
    return [
        (
            None if len(index) == len(robot.actuators) else np.array(index),
            law(physics, [robot.actuators[i] for i in index], robot),
        )
        for law, index in kinds.items()
    ]
