"""Walker2d: Roboschool's planar walker. Three versions (env ids ``…-v0``, ``-v1``, ``-v2``).

Figures from ``pybullet_data/mjcf/walker2d.xml`` (Roboschool's walker, global
coordinates, density 1000, ``inertiafromgeom``) and ``pybullet_envs``'
``Walker2DBulletEnv`` (power 0.40, gear 100 for hips and knees, 30 for the feet).
Rewritten here in local coordinates with explicit inertials, so that MuJoCo and PyBullet
build the same model. Joints are flexion / dorsiflexion positive.

Frames at reset (world, z up): torso centre at z = 1.25 (torso capsule 1.05…1.45),
hips at 1.05, knees at 0.60, ankles at 0.10; the feet (radius 0.06) start 4 cm above
the floor, as in Roboschool.

- **v0** (:func:`walker2d_v0`): exact solid-capsule inertias, joint damping 0.1, armature
  0.01, the planar hinge at the torso centre, gravity 9.81, friction 0.8, the paper's
  joint ranges; progress measured at the torso.
- **v1** (:func:`walker2d_v1`): Roboschool's walker as pybullet_envs simulates it — the
  inertias PyBullet's MJCF importer computes (:data:`IMPORTER_BOX_MARGIN`), no joint
  damping nor armature (the importer drops both), the planar hinge on the floor below the
  torso (where the MJCF puts it), gravity 9.8, friction 0.8 × 0.8, progress measured at
  the mean of Roboschool's 17 "parts" (:data:`ROBOSCHOOL_PARTS`), contacts observed one
  step late, PyBullet run with the ``"roboschool"`` settings preset; joint ranges the
  paper's (default) or the stock model's (``joint_ranges="roboschool"``). On PyBullet its
  paired episodes match pybullet_envs' to ~1e-4 in most episodes, but not all: PyBullet
  builds it from a URDF, with other numbers than the MJCF importer's.
- **v2** (:func:`walker2d_v2`): v1, with PyBullet's robot built by PyBullet's own MJCF
  importer from a walker2d.xml-style model (``"roboschool-mjcf"`` settings), so that its
  simulation is pybullet_envs' to the last bit (the importer's float32 numbers, inertia
  rule, massless hinge links, friction and collision margins). MuJoCo: unchanged from v1.

## Walker2d v2 (and v1) in detail: Roboschool's walker
``bipedbench/Walker2d-{pybullet,mujoco}-v2`` reproduce pybullet_envs'
``Walker2DBulletEnv-v0`` (pybullet 3.2.7): the inertias PyBullet's MJCF importer gives
walker2d.xml's capsules (the box inertia of each capsule's bounding box grown by 0.04 m
per side; pitch inertias torso / thigh / shank / foot 0.1126 / 0.1452 / 0.1069 /
0.0528 kg m²), no joint damping or armature (the importer drops both), the planar
hinge on the floor 1.25 m below the torso centre (where the MJCF puts it), gravity
9.8 m/s², friction 0.8 × 0.8, Roboschool's progress potential over its 17 parts,
foot contacts observed one step late (``obs[20:22]`` is the previous step's; zeros at
reset and after the first step), and on PyBullet the ``"roboschool"`` simulator
settings: link damping 0.04 (PyBullet's default), contact ERP 0.9, one
``stepSimulation`` of 4 internal substeps per control step with the torques set once,
and the torso pose, part positions and contacts read as that call leaves them (one
substep stale); v2 has PyBullet build the robot with its own MJCF importer, from a
model written like walker2d.xml (global coordinates, inertia from the geoms), as
pybullet_envs does (``"roboschool-mjcf"`` settings). With ``joint_ranges="roboschool"``
it is the stock model, and ``benchmarks/experiments/roboschool_parity.py`` runs both side
by side: the two simulations are identical to the last bit (``benchmarks/RESULTS.md``).

Known differences from pybullet_envs' walker:
- ``electricity`` uses the action clipped to [−1, 1]; Roboschool uses the raw action
  (they differ only for out-of-range actions, which both clip before applying).
- bipedbench computes rewards and observations in float64 (Roboschool: joint terms in
  float32): from the same simulator state they differ by rounding (≤ ~1e-6).
- v1 builds PyBullet's robot from a URDF with exact numbers (the importer parses the
  MJCF in float32 and lays the links out differently): its paired episodes agree with
  Roboschool's to < 1e-4 in most episodes, a few drift apart after a foot–floor
  contact; independent-seed means agree within their standard errors. v2 removes that.
- Roboschool's first episode after loading reads the link poses from before its reset
  (its first progress term is off); bipedbench has no such first-episode effect.
- On MuJoCo, v1 and v2 are the same model (figures, hinge, gravity, friction, potential, late
  contacts), but MuJoCo's contacts, limits and integrator are its own, so its scores
  are not comparable with PyBullet's; there is no link damping and no stale read.
"""

from __future__ import annotations

import dataclasses
import math

from bipedbench.rewards.default import DefaultRewardParams
from bipedbench.robots.description import (
    Body,
    Capsule,
    Joint,
    RobotDescription,
    Site,
    TorqueActuator,
    capsule_inertial,
)
from bipedbench.robots.model import RobotModel, WalkTaskConfig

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
    # hip at z = 1.05, foot capsule (radius 0.06) at z = 0.1: the sole 1.01 m below the hip
    leg_length=1.01,
)


def walker2d_v0() -> RobotModel:
    """Walker2d v0: the paper's ranges on bipedbench's own model (module docstring)."""
    return RobotModel(WALKER2D, WALKER2D_TASK)


# --- v1: Roboschool's walker ---------------------------------------------------------

#: PyBullet's MJCF importer gives a capsule the box inertia of its bounding box grown by
#: this much on every side (measured: pitch inertias torso / thigh / shank / foot
#: 0.1126 / 0.1452 / 0.1069 / 0.0528 kg m², reproduced to 1e-7 by this rule).
IMPORTER_BOX_MARGIN = 0.04
#: walker2d.xml's joints all turn about −y; with flexion-positive axes only the knee's
#: sign differs (its stock range −150°…0° is 0°…150° of flexion).
STOCK_RANGES_DEG = {"hip": (-150.0, 0.0), "knee": (0.0, 150.0), "ankle": (-45.0, 45.0)}
STOCK_SIGNS = {"hip": 1.0, "knee": -1.0, "ankle": 1.0}
#: ``joint_ranges`` env kwarg → (ranges, action/observation signs) per joint kind.
JOINT_RANGES = {
    "paper": (RANGES_DEG, {"hip": 1.0, "knee": 1.0, "ankle": 1.0}),
    "roboschool": (STOCK_RANGES_DEG, STOCK_SIGNS),
}
#: The planar joints of walker2d.xml sit at the world origin: on the floor, 1.25 m below
#: the torso centre.
HINGE = (0.0, 0.0, -1.25)
GRAVITY_V1 = 9.8
FRICTION_V1 = 0.8 * 0.8  # floor 0.8 × robot 0.8 (pybullet_envs' StadiumScene)
_KINDS = ("hip", "knee", "ankle")
_SEGMENTS = (("thigh", "hip"), ("shank", "knee"), ("foot", "ankle"))

#: Roboschool's progress potential uses the mean x of the robot's 17 "parts"
#: (``robot.parts`` of pybullet_envs): the three massless links of the planar joints (at
#: the hinge), the torso's centre of mass, per leg segment the massless link at its joint
#: and its centre of mass, and the floor. Site names here, Roboschool's part names in
#: the comments.
ROBOSCHOOL_PARTS: tuple[str, ...] = (
    "root_x_link",  # link0_2
    "root_z_link",  # link0_3
    "root_pitch_link",  # link0_4
    "torso_com",  # torso
    *(
        f"{side}_{name}"
        for side in ("right", "left")
        for segment, kind in _SEGMENTS
        for name in (kind, f"{segment}_com")  # link0_6 / thigh, link0_8 / leg, …
    ),
    "floor",  # floor
)


def _v1_sites(bodies: tuple[Body, ...]) -> tuple[Site, ...]:
    by_name = {b.name: b for b in bodies}
    sites = [Site(name, "torso", HINGE) for name in ROBOSCHOOL_PARTS[:3]]
    sites.append(Site("torso_com", "torso", by_name["torso"].inertial.com))
    for side in ("right", "left"):
        for segment, kind in _SEGMENTS:
            body = by_name[f"{side}_{segment}"]
            sites.append(Site(f"{side}_{kind}", body.name, (0.0, 0.0, 0.0)))
            sites.append(Site(f"{side}_{segment}_com", body.name, body.inertial.com))
    sites.append(Site("floor", None, (0.0, 0.0, 0.0)))
    return tuple(sites)


def _v1_body(
    name: str, parent: str | None, pos: tuple[float, float, float], geom: Capsule, joint
) -> Body:
    inertial = capsule_inertial(
        geom.radius, geom.start, geom.end, DENSITY, box_margin=IMPORTER_BOX_MARGIN
    )
    return Body(name=name, parent=parent, pos=pos, inertial=inertial, geoms=(geom,), joint=joint)


def walker2d_v1(joint_ranges: str = "paper") -> RobotModel:
    """Walker2d v1, Roboschool's walker (module docstring).

    Args:
        joint_ranges: ``"paper"`` (hip −25°…115°, knee 0°…150°, ankle ±45°) or
            ``"roboschool"`` (stock walker2d.xml: hip −150°…0°, knee 0°…150°, ankle ±45°,
            and the stock sign of the knee in the action and the observation).
    """
    try:
        ranges, signs = JOINT_RANGES[joint_ranges]
    except KeyError:
        known = ", ".join(JOINT_RANGES)
        raise ValueError(f"joint_ranges must be one of {known}, got {joint_ranges!r}") from None

    def joint(name: str, kind: str) -> Joint:
        lo, hi = ranges[kind]
        return Joint(name, AXES[kind], (math.radians(lo), math.radians(hi)), 0.0, 0.0)

    bodies = [_v1_body("torso", None, (0.0, 0.0, 1.25), TORSO, None)]
    for side in ("right", "left"):
        bodies += [
            _v1_body(
                f"{side}_thigh", "torso", (0.0, 0.0, -0.2), THIGH, joint(f"{side}_hip", "hip")
            ),
            _v1_body(
                f"{side}_shank",
                f"{side}_thigh",
                (0.0, 0.0, -0.45),
                SHANK,
                joint(f"{side}_knee", "knee"),
            ),
            _v1_body(
                f"{side}_foot",
                f"{side}_shank",
                (0.0, 0.0, -0.5),
                FOOT,
                joint(f"{side}_ankle", "ankle"),
            ),
        ]
    description = RobotDescription(
        name="walker2d",
        bodies=tuple(bodies),
        actuators=WALKER2D.actuators,
        sagittal_joints=WALKER2D.sagittal_joints,
        feet=WALKER2D.feet,
        control_dt=WALKER2D.control_dt,
        substeps=WALKER2D.substeps,
        friction=FRICTION_V1,
        self_collision=False,
        planar_anchor=HINGE,
        gravity=GRAVITY_V1,
        sites=_v1_sites(tuple(bodies)),
        source=WALKER2D.source + f" as PyBullet imports it; joint_ranges={joint_ranges}",
    )
    task = WalkTaskConfig(
        reward=WALKER2D_TASK.reward,
        reset_noise=0.1,
        progress_sites=ROBOSCHOOL_PARTS,
        contacts_observed_late=True,
        joint_signs=tuple(signs[k] for _side in ("right", "left") for k in _KINDS),
        leg_length=WALKER2D_TASK.leg_length,
    )
    return RobotModel(description, task, sim_settings="roboschool")


def walker2d_v2(joint_ranges: str = "paper") -> RobotModel:
    """Walker2d v2: v1 with PyBullet's robot built by its MJCF importer (module docstring).

    Args:
        joint_ranges: as for :func:`walker2d_v1`.
    """
    v1 = walker2d_v1(joint_ranges)
    return dataclasses.replace(v1, sim_settings="roboschool-mjcf")
