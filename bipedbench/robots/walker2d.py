"""Walker2d: Roboschool's planar walker, with the paper's joint ranges.

Figures from ``pybullet_data/mjcf/walker2d.xml`` (Roboschool's walker, global
coordinates, density 1000, ``inertiafromgeom``) and ``pybullet_envs``'
``Walker2DBulletEnv`` (power 0.40, gear 100 for hips and knees, 30 for the feet).
Rewritten here in local coordinates with explicit inertials (exact solid capsules), so
that MuJoCo and PyBullet build the same model. Joint ranges are the paper's: hip
−25°…115°, knee 0°…150°, ankle −45°…45°, flexion / dorsiflexion positive.

Frames at reset (world, z up): torso centre at z = 1.25 (torso capsule 1.05…1.45),
hips at 1.05, knees at 0.60, ankles at 0.10; the feet (radius 0.06) start 4 cm above
the floor, as in Roboschool.
"""

from __future__ import annotations

import math

from bipedbench.rewards.default import DefaultRewardParams
from bipedbench.robots.description import (
    Body,
    Capsule,
    Joint,
    RobotDescription,
    TorqueActuator,
    capsule_inertial,
)
from bipedbench.task import WalkTaskConfig

DENSITY = 1000.0
POWER = 0.40
GEAR = {"hip": 100.0, "knee": 100.0, "ankle": 30.0}
JOINT_DAMPING = 0.1
JOINT_ARMATURE = 0.01
RANGES_DEG = {"hip": (-25.0, 115.0), "knee": (0.0, 150.0), "ankle": (-45.0, 45.0)}
# Axes chosen so that positive angles are flexion (hip, knee) and dorsiflexion (ankle).
AXES = {"hip": (0.0, -1.0, 0.0), "knee": (0.0, 1.0, 0.0), "ankle": (0.0, -1.0, 0.0)}

TORSO = Capsule(0.05, (0.0, 0.0, 0.2), (0.0, 0.0, -0.2))
THIGH = Capsule(0.05, (0.0, 0.0, 0.0), (0.0, 0.0, -0.45))
SHANK = Capsule(0.04, (0.0, 0.0, 0.0), (0.0, 0.0, -0.5))
FOOT = Capsule(0.06, (0.0, 0.0, 0.0), (0.2, 0.0, 0.0))


def _joint(name: str, kind: str) -> Joint:
    lo, hi = RANGES_DEG[kind]
    return Joint(
        name=name,
        axis=AXES[kind],
        range=(math.radians(lo), math.radians(hi)),
        damping=JOINT_DAMPING,
        armature=JOINT_ARMATURE,
    )


def _body(name: str, parent: str, pos: tuple[float, float, float], geom: Capsule, joint: Joint):
    inertial = capsule_inertial(geom.radius, geom.start, geom.end, DENSITY)
    return Body(name=name, parent=parent, pos=pos, inertial=inertial, geoms=(geom,), joint=joint)


def _leg(side: str) -> tuple[Body, ...]:
    return (
        _body(f"{side}_thigh", "torso", (0.0, 0.0, -0.2), THIGH, _joint(f"{side}_hip", "hip")),
        _body(
            f"{side}_shank",
            f"{side}_thigh",
            (0.0, 0.0, -0.45),
            SHANK,
            _joint(f"{side}_knee", "knee"),
        ),
        _body(
            f"{side}_foot",
            f"{side}_shank",
            (0.0, 0.0, -0.5),
            FOOT,
            _joint(f"{side}_ankle", "ankle"),
        ),
    )


WALKER2D = RobotDescription(
    name="walker2d",
    bodies=(
        Body(
            name="torso",
            parent=None,
            pos=(0.0, 0.0, 1.25),
            inertial=capsule_inertial(TORSO.radius, TORSO.start, TORSO.end, DENSITY),
            geoms=(TORSO,),
        ),
        *_leg("right"),
        *_leg("left"),
    ),
    actuators=tuple(
        TorqueActuator(joint=f"{side}_{j}", max_torque=POWER * GEAR[j])
        for side in ("right", "left")
        for j in ("hip", "knee", "ankle")
    ),
    sagittal_joints=(
        "right_hip",
        "right_knee",
        "right_ankle",
        "left_hip",
        "left_knee",
        "left_ankle",
    ),
    feet=("right_foot", "left_foot"),
    control_dt=0.0165,
    substeps=4,
    friction=0.8,
    self_collision=False,
    source="pybullet_data/mjcf/walker2d.xml (Roboschool) + pybullet_envs Walker2DBulletEnv",
)

WALKER2D_TASK = WalkTaskConfig(
    reward=DefaultRewardParams(alive_height=0.8, alive_max_pitch=1.0, joints_at_limit_cost=-0.1),
    reset_noise=0.1,
)
