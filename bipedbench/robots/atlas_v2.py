"""Atlas-v2: the authors' Webots Atlas, body and all — the robot the paper trained.

Source: hzm2016/SAC-AWMP, ``worlds/atlas_change_foot.wbt`` at cfac808 ("train the atlas
successfully") and the env ``controllers/rl/gym_webots.py`` at 72effa9 (read for facts;
nothing of it is copied). The block between the "generated" markers below was written by
``tools/gen_atlas_v2.py`` from the world's robot node (``tools/reference/``); a test reruns
it and compares. Every figure that is not in that block is a constant of this file, with its
source.

The body (65.95 kg, no arms, no head): one :class:`Body` per ODE body of the world — the robot
node and each hinge's end point, each merged with the solids attached to it without a joint,
as Webots merges them, so every one carries its 1 g, 1 kg m² placeholder ``Physics`` (17 in
all): the thigh, shank, talus and foot get ≈ +1 kg m² about every axis, the trunk (pelvis,
back chain, hip yaw and roll links) ≈ +9. Collision: the world's bounding objects, with the
changed foot (a 0.25 × 0.15 × 0.02 m box and two rods along its heel and toe edges, the sole
0.089 m below the ankle; the touch sensor's repeat of it is kept once).

Joints: the six leg pitch hinges at the world's anchors, damping 0.1 N m s/rad, and no hard
stops (the world has none: ``Joint.limited`` is False); the world's motor ranges — hip
−30°…100° of flexion (the world's −100°…30°, extension positive), knee 0…140°, ankle ±40° —
only set where the action maps (``setPosition(mid + half · a)``: a = 0 is hip 35° of flexion,
knee 70°, ankle 0). The axes are flipped where needed for the description's convention
(hip and knee flexion, ankle dorsiflexion positive), so the world's hip and ankle signs are
the opposite of ours. The other ten motors (back, neck, hip yaw and roll, ankle roll) are set
to 0 at reset and never commanded again: the back pitch and the neck are servos holding 0
with their torques (:data:`SERVO_HELD`), the other eight are rigid (``HELD_MOTORS`` lists all
ten; ``benchmarks/experiments/atlas_v2_held.py`` measured which loads reach their torques).

Actuation: v1's servos on the six pitch joints (``ServoActuator``: velocity
10 · (target − q) capped at 12 rad/s, held with at most 260 / 220 / 220 N m). Contact:
Webots' defaults, as the world sets none — Coulomb friction 1, bounce 0.5 above 0.01 m/s,
soft contact ``softERP 0.2``, ``softCFM 0.001`` at the 4 ms step: a spring of
ERP / (CFM · dt) = 5 × 10⁴ N/m and a damper of (1 − ERP) / CFM = 800 N s/m per contact point
(:data:`CONTACT`; each backend's nearest equivalent, see its docstring). PyBullet takes the
spring, the damper and the bounce per contact point, as ODE; MuJoCo has neither per-point
springs nor restitution: it gets the stance's natural frequency and damping ratio, but hardly
sags (measured by ``benchmarks/experiments/atlas_v2_contact.py``: at rest MuJoCo's soles sit
0.0 mm into the floor, PyBullet's 2.2 mm; ODE's 8 stance points would give 1.6 mm).

Where the simulators cannot do what Webots does: the boom is a planar constraint here (the
authors' is a 20 m rod, so their pelvis rolls and yaws 1/20 rad per metre along its circle);
Webots' solver ERP 0.8 / CFM 1e-7 has no counterpart (both simulators hold the joints in
reduced coordinates, exactly); the touch sensor's repeat of the foot's bounding object, which
in ODE adds contact points under each foot, is kept once.

Task: v1's reset (q = 0, no noise), alive rule, electricity and joints-at-limit; the
observation as the authors compute it (``WalkTaskConfig.observation = "webots"``): their
position normalisation per joint (:data:`OBS_NORM`), their joint speed (half the change of
that over a control step), pitch and roll / π, the speeds in their order, and zeros where they
put zeros, in the suite's 22 entries.
"""

from __future__ import annotations

import math

from bipedbench.rewards.default import DefaultRewardParams
from bipedbench.robots.atlas import (
    SAGITTAL_JOINTS,
    WEBOTS_MAX_TORQUE,
    WEBOTS_MAX_VELOCITY,
    WEBOTS_SERVO_GAIN,
)
from bipedbench.robots.description import (
    Body,
    Box,
    Cylinder,
    Inertial,
    Joint,
    RobotDescription,
    ServoActuator,
    SoftContact,
    Sphere,
)
from bipedbench.robots.model import RobotModel, WalkTaskConfig

#: The world's pelvis (GPS) height at reset, m (``Robot`` translation, Webots' y-up world):
#: the soles, 0.935 m below the pelvis at q = 0, are then 0.5 mm into the floor's soft contact.
PELVIS_HEIGHT = 0.9345
#: The world's ``basicTimeStep`` (one Webots step per env step), simulated in 4 physics steps.
CONTROL_DT = 0.004
SUBSTEPS = 4
#: Webots' default ContactProperties (the world defines none) and WorldInfo's step.
WEBOTS_SOFT_ERP = 0.2
WEBOTS_SOFT_CFM = 0.001
CONTACT = SoftContact(
    stiffness=WEBOTS_SOFT_ERP / (WEBOTS_SOFT_CFM * CONTROL_DT),
    damping=(1.0 - WEBOTS_SOFT_ERP) / WEBOTS_SOFT_CFM,
    restitution=0.5,
    bounce_velocity=0.01,
)
FRICTION = 1.0
#: World sign → description sign of each pitch joint kind (the world: hip + = extension,
#: knee + = flexion, ankle + = plantarflexion).
PITCH_SIGN = {"hpy": -1.0, "kny": 1.0, "aky": -1.0}
#: gym_webots' normalised position, in the description's signs: (q − offset) / scale with
#: (offset, scale) in degrees — hip (−q_w − 35°) / 80°, knee 1 − q / 75°, ankle −q_w / 45°.
OBS_NORM_DEG = {"hpy": (35.0, 80.0), "kny": (75.0, -75.0), "aky": (0.0, 45.0)}
OBS_NORM = tuple(
    (
        math.radians(OBS_NORM_DEG[j.rsplit("_", 1)[1]][0]),
        math.radians(OBS_NORM_DEG[j.rsplit("_", 1)[1]][1]),
    )
    for j in SAGITTAL_JOINTS
)


#: The held motors simulated as servos holding 0 (the rest are rigid):
#: ``benchmarks/experiments/atlas_v2_held.py`` measured, with every held joint locked, the
#: load each would carry. Under random actions and TD3's exploration the back pitch (206.8 N m)
#: was over its torque on 25–39 % of the steps and the neck (5 N m, holding a 1 kg m²
#: placeholder) on 70 %, so in Webots those two give way; the other eight stayed under their
#: torques at every step (the boom keeps the loads in the sagittal plane).
SERVO_HELD = ("BackMby", "NeckAy")


def _held(
    motor: str, axis: tuple[float, float, float], world_range: tuple[float, float], damping: float
) -> Joint | None:
    """A held motor's hinge (:data:`SERVO_HELD`; no hard stop), or ``None``: rigid."""
    if motor not in SERVO_HELD:
        return None
    return Joint(name=motor, axis=axis, range=world_range, damping=damping, limited=False)


def _pitch(
    name: str, axis: tuple[float, float, float], world_range: tuple[float, float], damping: float
) -> Joint:
    """A leg pitch joint in the description's sign, over its motor's range, without stops."""
    sign = PITCH_SIGN[name.rsplit("_", 1)[1]]
    lo, hi = world_range if sign > 0 else (-world_range[1], -world_range[0])
    return Joint(
        name=name,
        axis=(sign * axis[0], sign * axis[1], sign * axis[2]),
        range=(lo, hi),
        damping=damping,
        limited=False,
    )


# --- begin generated by tools/gen_atlas_v2.py (do not edit by hand) ---
# Source: atlas_change_foot.robot.json (the DEF Atlas Robot node of atlas_change_foot.wbt).

#: The world's other motors, set to 0 at reset and never commanded again: motor →
#: (the body it holds to its parent, its axis in that body's frame, maxTorque N m).
HELD_MOTORS: dict[str, tuple[str, tuple[float, float, float], float]] = {
    "BackLbz": ("ltorso", (0.0, 0.0, 1.0), 124.016),
    "BackMby": ("mtorso", (0.0, 1.0, 0.0), 206.843),
    "BackUbx": ("utorso", (1.0, 0.0, 0.0), 94.91),
    "NeckAy": ("neck", (0.0, 1.0, 0.0), 5.0),
    "LLegUhz": ("l_uglut", (0.0, 0.0, 1.0), 110.0),
    "LLegMhx": ("l_lglut", (1.0, 0.0, 0.0), 180.0),
    "LLegLax": ("l_foot", (1.0, 0.0, 0.0), 90.0),
    "RLegUhz": ("r_uglut", (0.0, 0.0, 1.0), 260.0),
    "RLegMhx": ("r_lglut", (1.0, 0.0, 0.0), 180.0),
    "RLegLax": ("r_foot", (1.0, 0.0, 0.0), 90.0),
}

BODIES: tuple[Body, ...] = (
    Body(  # pelvis: Atlas + pelvis (1 placeholder)
        name="pelvis",
        parent=None,
        pos=(0.0, 0.0, PELVIS_HEIGHT),
        inertial=Inertial(
            14.2539,
            (0.011099221266, 0.0, 0.027098098766),
            (1.124400734358, 1.09580085756, 1.116700123201, 0.0008, -0.000700300789, -0.0005),
        ),
        geoms=(
            Cylinder(
                0.092,
                0.03,
                pos=(0.046, 0.0, -0.02),
                quat=(0.707388269169, 0.706825181104, 0.0, 0.0),
            ),
            Cylinder(
                0.092,
                0.03,
                pos=(-0.03, 0.0, -0.02),
                quat=(0.707388269169, 0.706825181104, 0.0, 0.0),
            ),
            Cylinder(
                0.13,
                0.022,
                pos=(0.0, 0.042, 0.06),
                quat=(0.999999920733, -0.000398163387, 0.0, 0.0),
            ),
            Cylinder(
                0.13,
                0.022,
                pos=(0.0, -0.042, 0.06),
                quat=(0.999999920733, -0.000398163387, 0.0, 0.0),
            ),
        ),
    ),
    Body(  # ltorso: BackLbz + Ltorso (1 placeholder)
        name="ltorso",
        parent="pelvis",
        pos=(-0.0125, 0.0, 0.0),
        joint=_held(
            "BackLbz", axis=(0.0, 0.0, 1.0), world_range=(-0.610865, 0.610865), damping=0.1
        ),
        inertial=Inertial(
            1.921,
            (-0.01129251848, -3.152018e-06, 0.074644622592),
            (
                1.003914774722,
                1.003422642309,
                1.001745047587,
                -5.0485e-08,
                -0.000341313635,
                4.87354e-07,
            ),
        ),
        geoms=(Sphere(0.01, pos=(0.0, 0.0, 0.0)),),
    ),
    Body(  # mtorso: Solid + Mtorso (1 placeholder)
        name="mtorso",
        parent="ltorso",
        pos=(0.0, 0.0, 0.09),
        joint=_held("BackMby", axis=(0.0, 1.0, 0.0), world_range=(-1.2, 1.28), damping=0.1),
        inertial=Inertial(
            0.551,
            (-0.008147845735, -0.013100680581, 0.030541869328),
            (
                1.000455287442,
                1.00048428301,
                1.000444453448,
                -6.1183336e-05,
                3.9650203e-05,
                5.3147147e-05,
            ),
        ),
        geoms=(
            Cylinder(
                0.017, 0.03, pos=(0.0, 0.0, 0.0), quat=(0.707388269169, 0.706825181104, 0.0, 0.0)
            ),
            Cylinder(
                0.015,
                0.02,
                pos=(0.0285, 0.0, 0.05),
                quat=(0.707106725136, -0.000281544031, 0.707106725136, 0.000281544031),
            ),
            Cylinder(
                0.015,
                0.02,
                pos=(-0.0285, 0.0, 0.05),
                quat=(0.707106725136, -0.000281544031, 0.707106725136, 0.000281544031),
            ),
        ),
    ),
    Body(  # utorso: Solid + Utorso (1 placeholder)
        name="utorso",
        parent="mtorso",
        pos=(0.0, 0.0, 0.05),
        joint=_held(
            "BackUbx", axis=(1.0, 0.0, 0.0), world_range=(-0.790809, 0.790809), damping=0.1
        ),
        inertial=Inertial(
            18.485,
            (0.019998918042, -0.000999945902, 0.210988585339),
            (
                1.395044519591,
                2.08904491857,
                1.327000400978,
                1.9999e-08,
                0.082995780228,
                -0.002999789011,
            ),
        ),
        geoms=(
            Box((0.1594, 0.12, 0.1581), pos=(0.0446, 0.0, 0.1869)),
            Cylinder(
                0.0363,
                0.22375,
                pos=(0.024, 0.16, 0.18),
                quat=(0.965822538771, -0.259204212163, 0.0, 0.0),
            ),
            Cylinder(
                0.0363,
                0.22375,
                pos=(0.024, -0.16, 0.18),
                quat=(0.966028643777, 0.258435019692, 0.0, 0.0),
            ),
        ),
    ),
    Body(  # neck: NeckAy (1 placeholder)
        name="neck",
        parent="utorso",
        pos=(0.01, 0.0, 0.43),
        joint=_held(
            "NeckAy", axis=(0.0, 1.0, 0.0), world_range=(-0.610865238, 1.13446401), damping=0.1
        ),
        inertial=Inertial(0.001, (0.0, 0.0, 0.0), (1.0, 1.0, 1.0, 0.0, 0.0, 0.0)),
    ),
    Body(  # l_uglut: LLegUhz + LUglut (1 placeholder)
        name="l_uglut",
        parent="pelvis",
        pos=(0.0, 0.089, 0.0),
        joint=_held("LLegUhz", axis=(0.0, 0.0, 1.0), world_range=(-0.32, 1.14), damping=0.1),
        inertial=Inertial(
            0.5176,
            (0.005282394691, -0.003440659799, 0.003124411971),
            (
                1.000742781642,
                1.000688216739,
                1.000412459819,
                -1.9751e-08,
                -2.7971436e-05,
                -2.1964e-08,
            ),
        ),
        geoms=(
            Cylinder(
                0.019096,
                0.078396,
                pos=(0.0, 0.0, 0.0),
                quat=(0.707106725136, -0.000281544031, 0.707106725136, 0.000281544031),
            ),
            Cylinder(
                0.019841,
                0.080842,
                pos=(0.0, 0.0, 0.0),
                quat=(0.999999920733, -0.000398163387, 0.0, 0.0),
            ),
        ),
    ),
    Body(  # l_lglut: Solid + LLglut (1 placeholder)
        name="l_lglut",
        parent="l_uglut",
        pos=(0.0, 0.0, 0.0),
        joint=_held("LLegMhx", axis=(1.0, 0.0, 0.0), world_range=(-0.47, 0.495), damping=0.1),
        inertial=Inertial(
            0.691,
            (0.013314803184, 0.017023727931, -0.031160040521),
            (
                1.000692588583,
                1.001269709896,
                1.001065337768,
                -2.2661396e-05,
                2.920571e-06,
                0.000138393229,
            ),
        ),
        geoms=(
            Cylinder(
                0.02009687,
                0.060306,
                pos=(0.049968, 0.022488, -0.0501165),
                quat=(0.707388269169, 0.706825181104, 0.0, 0.0),
            ),
            Cylinder(
                0.02,
                0.12,
                pos=(0.0, 0.0, 0.0),
                quat=(0.707106725136, -0.000281544031, 0.707106725136, 0.000281544031),
            ),
        ),
    ),
    Body(  # l_uleg: Solid + LUleg (1 placeholder)
        name="l_uleg",
        parent="l_lglut",
        pos=(0.05, 0.0, -0.05),
        joint=_pitch("l_leg_hpy", axis=(0.0, 1.0, 0.0), world_range=(-1.75, 0.524), damping=0.1),
        inertial=Inertial(
            7.341,
            (0.0, 0.0, -0.209971393543),
            (1.090044093993, 1.090044093993, 1.02, 0.0, 0.0, 0.0),
        ),
        geoms=(
            Cylinder(
                0.1,
                0.1,
                pos=(-0.0179, 0.02085, -0.13),
                quat=(0.999999920733, -0.000398163387, 0.0, 0.0),
            ),
            Cylinder(
                0.07,
                0.15,
                pos=(-0.03, 0.01, -0.23),
                quat=(0.988770999559, -0.000393692441, -0.149438120628, -5.9500793e-05),
            ),
            Cylinder(
                0.07,
                0.15,
                pos=(-0.005, 0.01, -0.23),
                quat=(0.988770999559, -0.000393692441, 0.149438120628, 5.9500793e-05),
            ),
            Cylinder(
                0.07,
                0.15,
                pos=(-0.02, 0.03, -0.23),
                quat=(0.992147947667, -0.125069780286, 0.0, 0.0),
            ),
        ),
    ),
    Body(  # l_lleg: Solid + LLleg (1 placeholder)
        name="l_lleg",
        parent="l_uleg",
        pos=(-0.05, 0.0, -0.374),
        joint=_pitch(
            "l_leg_kny", axis=(0.0, 1.0, 0.0), world_range=(-9.531517e-06, 2.45), damping=0.1
        ),
        inertial=Inertial(
            4.368,
            (0.000999771062, 0.0, -0.186957188645),
            (1.077034960994, 1.076034961994, 1.010000001, 0.0, -0.002999813043, 0.0),
        ),
        geoms=(Box((0.07325, 0.06025, 0.238), pos=(-0.00345, 0.00295, -0.1913)),),
    ),
    Body(  # l_talus: Solid + LTalus (1 placeholder)
        name="l_talus",
        parent="l_lleg",
        pos=(0.0, 0.0, -0.422),
        joint=_pitch("l_leg_aky", axis=(0.0, 1.0, 0.0), world_range=(-0.698, 0.698), damping=0.1),
        inertial=Inertial(0.818, (0.0, 0.0, 0.0), (1.001, 1.0035, 1.004, 0.0, 0.0, 0.0)),
        geoms=(
            Cylinder(
                0.010181,
                0.029542,
                pos=(0.0, 0.0, 0.0),
                quat=(0.707106725136, -0.000281544031, 0.707106725136, 0.000281544031),
            ),
            Cylinder(
                0.010348,
                0.010059,
                pos=(0.0, 0.0, 0.0),
                quat=(0.707388269169, 0.706825181104, 0.0, 0.0),
            ),
        ),
    ),
    Body(  # l_foot: Solid + LFoot + LFsr (1 placeholder)
        name="l_foot",
        parent="l_talus",
        pos=(0.0, 0.0, 0.0),
        joint=_held("LLegLax", axis=(1.0, 0.0, 0.0), world_range=(-0.436, 0.436), damping=0.1),
        inertial=Inertial(
            1.635,
            (0.026983486239, 0.0, -0.066959021407),
            (1.002004486254, 1.007005214809, 1.008000728554, 0.0, 1.807894e-06, 0.0),
        ),
        geoms=(
            Cylinder(
                0.01,
                0.15,
                pos=(0.175, 0.0, -0.079),
                quat=(0.707106781187, -0.707106781187, 0.0, 0.0),
            ),
            Cylinder(
                0.01,
                0.15,
                pos=(-0.075, 0.0, -0.079),
                quat=(0.707106781187, -0.707106781187, 0.0, 0.0),
            ),
            Box((0.125, 0.075, 0.01), pos=(0.05, 0.0, -0.079)),
        ),
    ),
    Body(  # r_uglut: RLegUhz + RUglut (1 placeholder)
        name="r_uglut",
        parent="pelvis",
        pos=(0.0, -0.089, 0.0),
        joint=_held("RLegUhz", axis=(0.0, 0.0, 1.0), world_range=(-1.14, 0.32), damping=0.1),
        inertial=Inertial(
            0.5176,
            (0.005282394691, 0.003440659799, 0.003124411971),
            (
                1.000742781642,
                1.000688216739,
                1.000412459819,
                1.9751e-08,
                -2.7971436e-05,
                2.1964e-08,
            ),
        ),
        geoms=(
            Cylinder(
                0.019096,
                0.078396,
                pos=(0.0, 0.0, 0.0),
                quat=(0.707106725136, -0.000281544031, 0.707106725136, 0.000281544031),
            ),
            Cylinder(
                0.019841,
                0.080842,
                pos=(0.0, 0.0, 0.0),
                quat=(0.999999920733, -0.000398163387, 0.0, 0.0),
            ),
        ),
    ),
    Body(  # r_lglut: Solid + RLglut (1 placeholder)
        name="r_lglut",
        parent="r_uglut",
        pos=(0.0, 0.0, 0.0),
        joint=_held("RLegMhx", axis=(1.0, 0.0, 0.0), world_range=(-0.495, 0.47), damping=0.1),
        inertial=Inertial(
            0.691,
            (0.013314803184, -0.017023727931, -0.031160040521),
            (
                1.000692588583,
                1.001269709896,
                1.001065337768,
                2.2661396e-05,
                2.920571e-06,
                -0.000138393229,
            ),
        ),
        geoms=(
            Cylinder(
                0.02009687,
                0.060306,
                pos=(0.049968, -0.022488, -0.0501165),
                quat=(0.707388269169, 0.706825181104, 0.0, 0.0),
            ),
            Cylinder(
                0.02,
                0.12,
                pos=(0.0, 0.0, 0.0),
                quat=(0.707106725136, -0.000281544031, 0.707106725136, 0.000281544031),
            ),
        ),
    ),
    Body(  # r_uleg: Solid + RUleg (1 placeholder)
        name="r_uleg",
        parent="r_lglut",
        pos=(0.05, 0.0, -0.05),
        joint=_pitch("r_leg_hpy", axis=(0.0, 1.0, 0.0), world_range=(-1.745, 0.524), damping=0.1),
        inertial=Inertial(
            7.341,
            (0.0, 0.0, -0.209971393543),
            (1.090044093993, 1.090044093993, 1.02, 0.0, 0.0, 0.0),
        ),
        geoms=(
            Cylinder(
                0.1,
                0.1,
                pos=(-0.0179, -0.02085, -0.13),
                quat=(0.999999920733, -0.000398163387, 0.0, 0.0),
            ),
            Cylinder(
                0.07,
                0.15,
                pos=(-0.03, -0.01, -0.23),
                quat=(0.988770999559, -0.000393692441, -0.149438120628, -5.9500793e-05),
            ),
            Cylinder(
                0.07,
                0.15,
                pos=(-0.005, -0.01, -0.23),
                quat=(0.988770999559, -0.000393692441, 0.149438120628, 5.9500793e-05),
            ),
            Cylinder(
                0.07,
                0.15,
                pos=(-0.02, -0.03, -0.23),
                quat=(0.992247229495, 0.124279666719, 0.0, 0.0),
            ),
        ),
    ),
    Body(  # r_lleg: Solid + RLleg (1 placeholder)
        name="r_lleg",
        parent="r_uleg",
        pos=(-0.05, 0.0, -0.374),
        joint=_pitch(
            "r_leg_kny", axis=(0.0, 1.0, 0.0), world_range=(-3.3081671e-05, 2.45), damping=0.1
        ),
        inertial=Inertial(
            4.368,
            (0.000999771062, 0.0, -0.186957188645),
            (1.077034960994, 1.076034961994, 1.010000001, 0.0, -0.002999813043, 0.0),
        ),
        geoms=(Box((0.07325, 0.06025, 0.238), pos=(-0.00345, -0.00295, -0.1913)),),
    ),
    Body(  # r_talus: Solid + RTalus (1 placeholder)
        name="r_talus",
        parent="r_lleg",
        pos=(0.0, 0.0, -0.422),
        joint=_pitch("r_leg_aky", axis=(0.0, 1.0, 0.0), world_range=(-0.698, 0.698), damping=0.1),
        inertial=Inertial(0.818, (0.0, 0.0, 0.0), (1.001, 1.0035, 1.004, 0.0, 0.0, 0.0)),
        geoms=(
            Cylinder(
                0.010181,
                0.029542,
                pos=(0.0, 0.0, 0.0),
                quat=(0.707106725136, -0.000281544031, 0.707106725136, 0.000281544031),
            ),
            Cylinder(
                0.010348,
                0.010059,
                pos=(0.0, 0.0, 0.0),
                quat=(0.707388269169, 0.706825181104, 0.0, 0.0),
            ),
        ),
    ),
    Body(  # r_foot: Solid + RFoot + RFsr (1 placeholder)
        name="r_foot",
        parent="r_talus",
        pos=(0.0, 0.0, 0.0),
        joint=_held("RLegLax", axis=(1.0, 0.0, 0.0), world_range=(-0.436, 0.436), damping=0.1),
        inertial=Inertial(
            1.635,
            (0.026983857451, -2.220382e-06, -0.066883242082),
            (1.002004485509, 1.007005214075, 1.008000728582, -3.46e-10, 1.80948e-06, 1.889e-09),
        ),
        geoms=(
            Cylinder(
                0.01,
                0.15,
                pos=(0.175, 0.0, -0.079),
                quat=(0.707106781187, -0.707106781187, 0.0, 0.0),
            ),
            Cylinder(
                0.01,
                0.15,
                pos=(-0.075, 0.0, -0.079),
                quat=(0.707106781187, -0.707106781187, 0.0, 0.0),
            ),
            Box((0.125, 0.075, 0.01), pos=(0.05, 0.0, -0.079)),
        ),
    ),
)
# Total mass 65.9531 kg.
# --- end generated ---


ATLAS_V2 = RobotDescription(
    name="atlas_v2",
    bodies=BODIES,
    actuators=tuple(
        ServoActuator(
            joint=j,
            max_torque=WEBOTS_MAX_TORQUE[j.rsplit("_", 1)[1]],
            gain=WEBOTS_SERVO_GAIN,
            max_velocity=WEBOTS_MAX_VELOCITY,
        )
        for j in SAGITTAL_JOINTS
    ),
    sagittal_joints=SAGITTAL_JOINTS,
    feet=("r_foot", "l_foot"),
    control_dt=CONTROL_DT,
    substeps=SUBSTEPS,
    friction=FRICTION,
    # Webots' Robot.selfCollision defaults to FALSE and the world keeps it
    self_collision=False,
    planar_joint_names=("boom_x", "boom_z", "boom_pitch"),
    contact=CONTACT,
    held_servos=tuple(
        ServoActuator(
            joint=motor,
            max_torque=HELD_MOTORS[motor][2],
            gain=WEBOTS_SERVO_GAIN,
            max_velocity=WEBOTS_MAX_VELOCITY,
        )
        for motor in SERVO_HELD
    ),
    source="atlas_change_foot.wbt (hzm2016/SAC-AWMP at cfac808, Webots R2019b)",
)

ATLAS_V2_TASK = WalkTaskConfig(
    reward=DefaultRewardParams(
        alive_height=0.5,
        alive_max_pitch=1.0,
        joints_at_limit_cost=-0.2,
        feet_collision_cost=0.0,
        electricity="webots",
    ),
    reset_noise=0.0,
    reset_joint_pos=(0.0,) * 6,
    max_episode_steps=1000,
    observation="webots",
    joint_obs_norm=OBS_NORM,
    # hip pitch → knee 0.374, knee → ankle 0.422, ankle → sole 0.089 m (the frames above)
    leg_length=0.885,
)


def atlas_v2() -> RobotModel:
    """Atlas-v2: the authors' Webots robot (this module's docstring)."""
    return RobotModel(ATLAS_V2, ATLAS_V2_TASK, sim_settings="webots-soft")
