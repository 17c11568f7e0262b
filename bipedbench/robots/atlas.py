"""Boom-constrained Atlas: the Atlas v4 on a boom that keeps it in the sagittal plane.

Figures (masses, inertia tensors, centres of mass, joint origins, URDF efforts and
damping, collision primitives) from ``atlas_v4_with_multisense.urdf`` — the Atlas v4 (DRC)
URDF packaged in ``roboschool==1.0.49`` (``roboschool/models_robot/atlas_description/``),
the model of Roboschool's ``RoboschoolAtlasForwardWalk``; roboschool cut the ankle efforts
to 92 N m (aky) / 45 N m (akx). The block between the "generated" markers below was
written by ``tools/gen_atlas.py`` from that file; rerun the script to regenerate it.

Every URDF link is its own body (31 bodies, 182.42 kg). The pelvis is the root, attached
to the world by the boom (slide x, slide z, hinge y). Only the six sagittal leg joints
move; every other joint is locked (a rigid attachment) at 0, except the shoulders
``l_arm_shx`` / ``r_arm_shx`` at −1.3 / +1.3 rad, which hold the arms down instead of
in the URDF's T-pose. The sagittal joints keep the URDF's origins and damping, but their
axes are flipped where needed so that positive = hip/knee flexion, ankle dorsiflexion
(the URDF's hpy and aky are positive in extension / plantarflexion; kny already is
flexion), and their ranges are the paper's: hip −25°…115°, knee 0°…150°, ankle ±45°.
Frames at q = 0: hips 0.066 m below the pelvis origin, knees 0.374 m below the hips
(0.05 m behind), ankles 0.422 m below the knees, soles 0.0741 m below the ankles.

Two versions share these bodies. v1 (``ATLAS_V1``, ``atlas_v1``, at the end of this file):
the authors' Webots servos (``ServoActuator``: velocity 10 · (target − q) capped at
12 rad/s, held with at most 260 / 220 / 220 N m), their reset at q = 0 without noise, alive
rule and electricity; see ``BipedEnv``'s "Atlas v1". v0 (``ATLAS``) is described below.

v0 control: PD position control, ``τ = clip(kp (target − q) − kd q̇, ±effort)`` at every
physics step, with the URDF efforts as torque limits (hpy 840, kny 890, aky 92 N m). See
``GAINS`` for the gains and why; the control step is the paper's Webots 4 ms.

## Atlas v0 in detail
``bipedbench/Atlas-mujoco-v0`` and ``bipedbench/Atlas-pybullet-v0``.
- Model: the Atlas v4 URDF ``atlas_v4_with_multisense.urdf`` of ``roboschool==1.0.49``
  (ankle efforts cut to 92 N m there), written out as bipedbench's own description by
  ``tools/gen_atlas.py``: 31 bodies, 182.42 kg, full inertia tensors, box / cylinder /
  sphere collision primitives. The boom is slide x, slide z, hinge y at the pelvis
  origin. Only the six sagittal leg joints move; every other joint is locked at 0,
  except ``l_arm_shx`` / ``r_arm_shx`` at −1.3 / +1.3 rad (arms down, not T-pose).
  Self-collision is on, except between a body and its ancestors (and what is rigidly
  attached to them); the feet collide with the floor.
- Action: six joint-angle targets; ``a`` in [−1, 1] maps linearly onto the paper's
  ranges (hip −25°…115°, knee 0°…150°, ankle ±45°, flexion / dorsiflexion positive;
  the URDF's hip and ankle axes are flipped for that), so ``obs[8:20:2]`` as the action
  targets the current angles. PD at every physics step, the same law on both
  backends: ``τ = clip(kp (target − q) − kd q̇, ±effort)``, kp / kd = 5000 / 200
  (hip), 5000 / 150 (knee), 4000 / 15 (ankle) in N m/rad, N m s/rad; efforts are the
  URDF's 840 / 890 / 92 N m. The two ankles together (8000 N m/rad) are stiffer than
  gravity's pull on the body over them (m g L ≈ 1970 N m/rad); the hips and knees sag
  a few hundredths of a radian when standing; kd damps the swing leg about critically.
- Reset: hip 0.15, knee 0.3, ankle 0.15 rad (soles level, a few mm above the floor,
  centre of mass over the ankles) + uniform(−0.02, 0.02) rad per joint. Holding that
  pose (a constant action) balances open-loop: over seeds 0–19 it stood ≥ 2.4 s every
  time and the whole 4 s episode in 15 (MuJoCo) / 17 (PyBullet) of 20. Feeding back
  ``obs[8:20:2]`` every step makes the PD a pure damper (the target follows the
  sagging joint): the robot sinks and falls after about 1.5 s.
- Reward: r^d with the alive threshold 0.6 m on the pelvis origin (≈ 0.93 m when
  standing; about where Walker2d's 0.8 / 1.25 ratio puts it; the Webots original used
  0.5 on its own height measure) and |pitch| < 1 rad; joints_at_limit −0.2 per joint
  (the original Webots code); ``feet_collision`` can be non-zero (self-collision).
- Episode end as above: alive < 0 (pelvis below 0.6 m or |pitch| ≥ 1 rad), a
  simulator instability (none in 1000 random-action episodes on either backend,
  ``benchmarks/RESULTS.md``), or 1000 steps (4 s).
- Known differences: PyBullet simulates the locked bodies fused into 7 links (exact:
  same masses, centres of mass and inertias, tested); MuJoCo keeps all 31 bodies.
  PyBullet caps joint speeds at 100 rad/s (its default); MuJoCo does not (random
  actions swing the light feet up to ≈ 200 rad/s). MuJoCo integrates joint damping and
  the PD's kd implicitly (``implicitfast``), PyBullet explicitly; contacts and limits
  differ as for every robot (above). No armature on either backend.

## Atlas v1 in detail: the authors' actuation and task on v0's robot
``bipedbench/Atlas-mujoco-v1`` and ``bipedbench/Atlas-pybullet-v1``: v0's robot (the same
bodies, masses, inertias, geometry, joint ranges, boom, friction, 4 ms control step of
4 physics steps, 1000-step episodes) with the actuation and task of the authors' Webots
env (hzm2016/SAC-AWMP at 72effa9: ``code/webots/atlas_boom/controllers/rl/gym_webots.py``
and ``worlds/atlas_change_foot.wbt``). Each difference from v0, as decided:
- **Actuation, matched.** The authors call ``setPosition(mid + half-range · a)`` on each
  leg pitch motor. A Webots position motor commands, at every physics step, the joint
  velocity v = P · (target − q), P = 10 s⁻¹ (the default ``controlPID``; the world sets
  none), clipped to ``maxVelocity`` = 12 rad/s, and the physics engine's joint motor
  holds v with at most the motor's torque. Here that law
  (:class:`bipedbench.robots.description.ServoActuator`) at every 1 ms physics step:
  PyBullet's velocity motor (the same kind of solver constraint as Webots' ODE motor)
  with the torque limit as its force, and 20 solver iterations (with Roboschool's 5 the
  servos cannot hold a standing pose: it creeps and falls at step 906); MuJoCo, the
  same kind of constraint: friction loss (MuJoCo's force-bounded velocity constraint,
  solved with the contacts) on a tendon that couples the joint to a rotor turning at
  the commanded velocity (``bipedbench/backends/mujoco_actuators.py``, ``ServoLaw``). A velocity
  actuator with ``forcerange`` was measured and rejected: MuJoCo clamps its explicit
  force kv · (command − q̇) and drops its implicit term when clamped, so a stiff kv
  chatters between ± the limit (a lifted foot's 0.1 rad ankle step overshot 4-fold)
  and a soft one is no velocity constraint. Webots evaluates the law every 4 ms (its
  basic time step);
  here every 1 ms (the lag is the same to 0.1 %). So a small target step is followed as
  a first-order lag of 0.1 s, a large one at 12 rad/s, and exploration noise on the
  targets reaches the joints filtered rather than as torque spikes. Tests read all of
  this back from each simulator.
- **Torque limits, matched**: the world's ``maxTorque``, hip pitch 260, knee 220, ankle
  pitch 220 N m (v0: the URDF's 840 / 890 / 92).
- **Reset, matched**: every joint at 0 (straight legs, soles level, 1.9 mm above the
  floor, centre of mass 6 mm ahead of the ankles), all velocities 0, **no noise**: every
  episode starts from the same state whatever the seed, as the authors' (their robot
  settles 40 ms at q = 0 after a physics reset). So the deterministic evaluation
  episodes of one policy are identical. Holding q = 0 stands the whole 1000 steps on
  both simulators.
- **Alive, matched**: +1 while the pelvis (the authors' GPS) is above 0.5 m and
  |pitch| < 1 rad, else −1 and the episode ends (v0: 0.6 m).
- **Electricity, matched**: −2 · mean|τ/τ_max · s| − 0.1 · mean (τ/τ_max)², τ the
  torque the motors applied (their torque feedback; ``BipedState.joint_torque``) and s the
  authors' joint speed, half the change of the normalised angle over the control step
  (0.5 · dt · q̇ / half-range). v0 uses the action and 0.1 · q̇, which for position
  targets charges every target away from mid-range: a pull towards a crouch.
- **Feet collision, matched**: 0 (the authors' ``feet_collision_cost = 0``).
- **Joints at limit, kept** (the same in both): −0.2 per joint beyond 0.99 of its range,
  so straight knees at their 0° limit cost 0.4 per step, as in the authors' env.
- **Progress, kept**: the change of −(distance to a target 1 km ahead)/dt at the
  pelvis, which on the boom is the pelvis's forward speed, m/s; the authors measure the
  speed along their boom's tangent from the GPS. Their boom has a 20 m radius; ours is
  a planar constraint (an infinite radius).
- **Joint ranges, kept**: the paper's (hip −25°…115°, knee 0°…150°, ankle ±45°), over
  which the action maps and the observation normalises. The authors' world limits the
  motors to hip −30°…100°, knee 0°…140°, ankle ±40° and maps the action over those,
  while normalising the observation over the paper's ranges.
- **Observation, kept**: the suite's 22-dim layout (one layout for every robot); the
  authors' differs in scaling (pitch / π, joint speed as above).
"""

from __future__ import annotations

import dataclasses
import math

from bipedbench.rewards.default import DefaultRewardParams
from bipedbench.robots.description import (
    Body,
    Box,
    Cylinder,
    Inertial,
    Joint,
    PDActuator,
    RobotDescription,
    ServoActuator,
    Sphere,
)
from bipedbench.robots.model import RobotModel, WalkTaskConfig

SAGITTAL_JOINTS = ("r_leg_hpy", "r_leg_kny", "r_leg_aky", "l_leg_hpy", "l_leg_kny", "l_leg_aky")
RANGES_DEG = {"hpy": (-25.0, 115.0), "kny": (0.0, 150.0), "aky": (-45.0, 45.0)}
#: URDF axis sign → flexion-positive sign (URDF hpy, aky: +y is extension/plantarflexion).
AXIS_SIGN = {"hpy": -1.0, "kny": 1.0, "aky": -1.0}

#: (kp N m/rad, kd N m s/rad) per joint kind. Ankles: the body balances on them as an
#: inverted pendulum (centre of mass ≈ 1.1 m above them: m g L ≈ 1970 N m/rad), so the two
#: together must be stiffer than that (2 × 4000) to hold a pose open-loop; they saturate
#: at the 92 N m limit after 0.023 rad of error. Hips and knees: a standing load of
#: ≈ 100 N m sags them by ≈ 0.02 rad; saturation at ≈ 0.17 rad of error. kd damps the
#: swing leg about critically (ζ ≈ 0.8–1.2: leg ≈ 3.3 kg m² about the hip, shank + foot
#: ≈ 0.8 kg m² about the knee, foot ≈ 0.02 kg m² about the ankle); with 1 ms physics
#: steps the explicit PD (PyBullet) stays well inside its stability bound (kd·dt/I ≤ 0.8).
GAINS = {"hpy": (5000.0, 200.0), "kny": (5000.0, 150.0), "aky": (4000.0, 15.0)}
#: Rotor inertia of the sagittal joints, kg m² (MuJoCo models it; PyBullet has none).
ARMATURE = 0.0

#: The paper's Webots control step; 4 physics steps of 1 ms (no instability in 1000
#: random-action episodes on either backend; 0.5 ms: none in 100 MuJoCo episodes either,
#: at half the speed).
CONTROL_DT = 0.004
SUBSTEPS = 4
#: The URDF gives none; Roboschool's default, as for the Walker2d.
FRICTION = 0.8

#: Reset pose (rh, rk, ra, lh, lk, la), rad: knees slightly bent (a straight knee sits at
#: its range limit, which the joints-at-limit term penalises), soles level (ankle = knee −
#: hip), centre of mass 1.7 cm ahead of the ankles (over them, inside the feet).
RESET_POSE = (0.15, 0.3, 0.15, 0.15, 0.3, 0.15)
#: Pelvis origin at reset, m: the soles ≈ 3 mm above the floor in the reset pose.
PELVIS_HEIGHT = 0.938


def _sagittal(name: str, axis: tuple[float, float, float], damping: float) -> Joint:
    """A sagittal leg joint in the flexion-positive convention with the paper's range."""
    kind = name.rsplit("_", 1)[1]
    sign = AXIS_SIGN[kind]
    lo, hi = RANGES_DEG[kind]
    return Joint(
        name=name,
        axis=(sign * axis[0], sign * axis[1], sign * axis[2]),
        range=(math.radians(lo), math.radians(hi)),
        damping=damping,
        armature=ARMATURE,
    )


# --- begin generated by tools/gen_atlas.py (do not edit by hand) ---
# Source: atlas_v4_with_multisense.urdf (Atlas v4, roboschool 1.0.49).

#: URDF efforts of the sagittal joints, N m (the actuators' torque limits).
URDF_EFFORT: dict[str, float] = {
    "r_leg_hpy": 840.0,
    "r_leg_kny": 890.0,
    "r_leg_aky": 92.0,
    "l_leg_hpy": 840.0,
    "l_leg_kny": 890.0,
    "l_leg_aky": 92.0,
}

BODIES: tuple[Body, ...] = (
    Body(  # pelvis
        name="pelvis",
        parent=None,
        pos=(0.0, 0.0, PELVIS_HEIGHT),
        inertial=Inertial(
            9.509, (0.0111, 0.0, 0.0271), (0.1244, 0.0958, 0.1167, 0.0008, -0.0007, -0.0005)
        ),
        geoms=(
            Cylinder(
                0.11,
                0.06,
                pos=(0.046, 0.0, 0.01),
                quat=(0.707106781186546, 0.707106781186549, 0.0, 0.0),
            ),
            Cylinder(
                0.11,
                0.06,
                pos=(-0.03, 0.0, 0.01),
                quat=(0.707106781186546, 0.707106781186549, 0.0, 0.0),
            ),
            Cylinder(0.16, 0.05, pos=(0.01, 0.042, 0.09)),
            Cylinder(0.16, 0.05, pos=(0.01, -0.042, 0.09)),
            Box((0.05, 0.075, 0.1), pos=(-0.1, 0.0, -0.02)),
        ),
    ),
    Body(  # l_uglut, locked joint l_leg_hpz at 0.0 rad
        name="l_uglut",
        parent="pelvis",
        pos=(0.0, 0.089, 0.0),
        inertial=Inertial(
            1.959,
            (0.00529262, -0.00344732, 0.00313046),
            (0.00074276, 0.000688179, 0.00041242, -3.79607e-08, -2.79549e-05, -3.2735e-08),
        ),
        geoms=(
            Box(
                (0.025, 0.05, 0.05),
                pos=(0.01, 0.005, 0.0),
                quat=(0.965693637430678, 0.259684036139894, 0.0, 0.0),
            ),
            Cylinder(0.019841, 0.080842, pos=(0.0, 0.0, 0.0)),
        ),
    ),
    Body(  # ltorso, locked joint back_bkz at 0.0 rad
        name="ltorso",
        parent="pelvis",
        pos=(-0.0125, 0.0, 0.0),
        inertial=Inertial(
            2.27,
            (-0.0112984, -3.15366e-06, 0.0746835),
            (0.0039092, 0.00341694, 0.00174492, -5.04491e-08, -0.000342157, 4.87119e-07),
        ),
    ),
    Body(  # r_uglut, locked joint r_leg_hpz at 0.0 rad
        name="r_uglut",
        parent="pelvis",
        pos=(0.0, -0.089, 0.0),
        inertial=Inertial(
            1.959,
            (0.00529262, 0.00344732, 0.00313046),
            (0.00074276, 0.000688179, 0.00041242, 3.79607e-08, -2.79549e-05, 3.2735e-08),
        ),
        geoms=(
            Box(
                (0.025, 0.05, 0.05),
                pos=(0.01, -0.005, 0.0),
                quat=(0.965693637430678, -0.259684036139894, 0.0, 0.0),
            ),
            Cylinder(0.019841, 0.080842, pos=(0.0, 0.0, 0.0)),
        ),
    ),
    Body(  # l_lglut, locked joint l_leg_hpx at 0.0 rad
        name="l_lglut",
        parent="l_uglut",
        pos=(0.0, 0.0, 0.0),
        inertial=Inertial(
            0.898,
            (0.0133341, 0.0170484, -0.0312052),
            (0.000691326, 0.00126856, 0.00106487, -2.24344e-05, 2.50508e-06, 0.000137862),
        ),
        geoms=(
            Box((0.0625, 0.025, 0.04), pos=(0.015, 0.026, -0.028)),
            Cylinder(
                0.02009687,
                0.060306,
                pos=(0.05, 0.027488, -0.067),
                quat=(0.707106781186546, 0.707106781186549, 0.0, 0.0),
            ),
            Cylinder(
                0.02,
                0.144,
                pos=(0.0115, 0.0, 0.0),
                quat=(0.707106781186546, 0.0, 0.707106781186549, 0.0),
            ),
        ),
    ),
    Body(  # mtorso, locked joint back_bky at 0.0 rad
        name="mtorso",
        parent="ltorso",
        pos=(0.0, 0.0, 0.162),
        inertial=Inertial(
            0.799,
            (-0.00816266, -0.0131245, 0.0305974),
            (0.000454181, 0.000483282, 0.000444215, -6.10764e-05, 3.94009e-05, 5.27463e-05),
        ),
        geoms=(Cylinder(0.02, 0.15, pos=(0.0, 0.0, 0.02)),),
    ),
    Body(  # r_lglut, locked joint r_leg_hpx at 0.0 rad
        name="r_lglut",
        parent="r_uglut",
        pos=(0.0, 0.0, 0.0),
        inertial=Inertial(
            0.898,
            (0.0133341, -0.0170484, -0.0312052),
            (0.000691326, 0.00126856, 0.00106487, 2.24344e-05, 2.50508e-06, -0.000137862),
        ),
        geoms=(
            Box((0.0625, 0.025, 0.04), pos=(0.015, -0.026, -0.028)),
            Cylinder(
                0.02009687,
                0.060306,
                pos=(0.05, -0.027488, -0.067),
                quat=(0.707106781186546, 0.707106781186549, 0.0, 0.0),
            ),
            Cylinder(
                0.02,
                0.142,
                pos=(0.0105, 0.0, 0.0),
                quat=(0.707106781186546, 0.0, 0.707106781186549, 0.0),
            ),
        ),
    ),
    Body(  # l_uleg
        name="l_uleg",
        parent="l_lglut",
        pos=(0.05, 0.0225, -0.066),
        joint=_sagittal("l_leg_hpy", axis=(0.0, 1.0, 0.0), damping=0.1),
        inertial=Inertial(8.204, (0.0, 0.0, -0.21), (0.09, 0.09, 0.02, 0.0, 0.0, 0.0)),
        geoms=(
            Cylinder(0.09, 0.15, pos=(-0.0199, 0.00585, -0.122)),
            Cylinder(
                0.07,
                0.15,
                pos=(-0.032, -0.005, -0.224),
                quat=(0.988771077936042, 0.0, -0.149438132473599, 0.0),
            ),
            Cylinder(
                0.05,
                0.15,
                pos=(0.003, 0.015, -0.254),
                quat=(0.995082998314651, -0.074771473989202, 0.064771640655035, 0.004867002102014),
            ),
            Box((0.035, 0.019, 0.075), pos=(-0.007, -0.053, -0.052)),
            Box((0.035, 0.019, 0.07), pos=(-0.017, 0.0595, -0.049)),
        ),
    ),
    Body(  # utorso, locked joint back_bkx at 0.0 rad
        name="utorso",
        parent="mtorso",
        pos=(0.0, 0.0, 0.05),
        inertial=Inertial(
            84.409, (-0.0622, 0.0023, 0.3157), (1.577, 1.602, 0.565, -0.032, 0.102, 0.047)
        ),
        geoms=(
            Box((0.2, 0.175, 0.25), pos=(-0.102, 0.0, 0.25)),
            Box(
                (0.065, 0.25, 0.05),
                pos=(0.2, 0.0, 0.46),
                quat=(0.707140837031333, 0.0, 0.707072723701478, 0.0),
            ),
            Box(
                (0.1, 0.115, 0.05),
                pos=(0.2, 0.0, 0.285),
                quat=(0.659983145884982, 0.0, 0.751280405140293, 0.0),
            ),
            Box(
                (0.1, 0.09, 0.05),
                pos=(0.15, 0.0, 0.1),
                quat=(0.54030230586814, 0.0, 0.841470984807897, 0.0),
            ),
            Box((0.253153, 0.1708595, 0.06), pos=(-0.035, 0.0, 0.6265)),
            Cylinder(
                0.008,
                0.13,
                pos=(0.208, 0.0, 0.8215),
                quat=(0.707140837031333, 0.707072723701478, 0.0, 0.0),
            ),
            Cylinder(
                0.008,
                0.15,
                pos=(0.208, -0.125, 0.745),
                quat=(0.981495524750776, -0.191485077471322, 0.0, 0.0),
            ),
            Cylinder(
                0.008,
                0.15,
                pos=(0.208, 0.125, 0.745),
                quat=(0.981495524750776, 0.191485077471322, 0.0, 0.0),
            ),
            Cylinder(
                0.008,
                0.15,
                pos=(0.063, -0.125, 0.745),
                quat=(0.981495524750776, -0.191485077471322, 0.0, 0.0),
            ),
            Cylinder(
                0.008,
                0.15,
                pos=(0.063, 0.125, 0.745),
                quat=(0.981495524750776, 0.191485077471322, 0.0, 0.0),
            ),
            Cylinder(
                0.008,
                0.15,
                pos=(0.14, 0.06, 0.8215),
                quat=(0.500048163397374, 0.499999997680287, 0.499951836602626, 0.499999997680287),
            ),
            Cylinder(
                0.008,
                0.15,
                pos=(0.14, -0.06, 0.8215),
                quat=(0.500048163397374, 0.499999997680287, 0.499951836602626, 0.499999997680287),
            ),
            Box(
                (0.1, 0.125, 0.005),
                pos=(-0.029, 0.0, 0.731),
                quat=(0.947650726414816, 0.0, -0.319308785857001, 0.0),
            ),
            Cylinder(
                0.008,
                0.13,
                pos=(0.063, 0.0, 0.8215),
                quat=(0.707140837031333, 0.707072723701478, 0.0, 0.0),
            ),
            Cylinder(
                0.055,
                0.016,
                pos=(0.261, 0.156, 0.6215),
                quat=(0.707140837031333, 0.707072723701478, 0.0, 0.0),
            ),
            Cylinder(
                0.055,
                0.016,
                pos=(0.261, -0.156, 0.6215),
                quat=(0.707140837031333, 0.707072723701478, 0.0, 0.0),
            ),
        ),
    ),
    Body(  # r_uleg
        name="r_uleg",
        parent="r_lglut",
        pos=(0.05, -0.0225, -0.066),
        joint=_sagittal("r_leg_hpy", axis=(0.0, 1.0, 0.0), damping=0.1),
        inertial=Inertial(8.204, (0.0, 0.0, -0.21), (0.09, 0.09, 0.02, 0.0, 0.0, 0.0)),
        geoms=(
            Cylinder(0.09, 0.15, pos=(-0.0199, -0.00585, -0.122)),
            Cylinder(
                0.07,
                0.15,
                pos=(-0.032, 0.005, -0.224),
                quat=(0.988771077936042, 0.0, -0.149438132473599, 0.0),
            ),
            Cylinder(
                0.05,
                0.15,
                pos=(0.003, -0.015, -0.254),
                quat=(0.995082998314651, 0.074771473989202, 0.064771640655035, -0.004867002102014),
            ),
            Box((0.035, 0.019, 0.075), pos=(-0.007, 0.053, -0.052)),
            Box((0.035, 0.019, 0.07), pos=(-0.017, -0.0595, -0.049)),
        ),
    ),
    Body(  # l_lleg
        name="l_lleg",
        parent="l_uleg",
        pos=(-0.05, 0.0, -0.374),
        joint=_sagittal("l_leg_kny", axis=(0.0, 1.0, 0.0), damping=0.2),
        inertial=Inertial(4.515, (0.001, 0.0, -0.187), (0.077, 0.076, 0.01, 0.0, -0.003, 0.0)),
        geoms=(
            Cylinder(
                0.07,
                0.4,
                pos=(0.02, 0.00295, -0.182),
                quat=(0.998750260394966, 0.0, 0.049979169270678, 0.0),
            ),
        ),
    ),
    Body(  # head, locked joint neck_ry at 0.0 rad
        name="head",
        parent="utorso",
        pos=(0.2546, 0.0, 0.6215),
        inertial=Inertial(
            1.41984,
            (-0.075493, 3.3383e-05, 0.02774),
            (0.0039688, 0.0041178, 0.0035243, -1.5797e-06, -0.00089293, -6.8415e-07),
        ),
        geoms=(
            Box((0.06555, 0.06, 0.02955), pos=(-0.0503, 0.0, -0.00195)),
            Box((0.0234, 0.06, 0.0592), pos=(-0.093, 0.0, 0.0868)),
        ),
    ),
    Body(  # l_clav, locked joint l_arm_shz at 0.0 rad
        name="l_clav",
        parent="utorso",
        pos=(0.1406, 0.2256, 0.4776),
        quat=(-1.03e-13, 0.0, 0.0, 1.0),
        inertial=Inertial(4.466, (0.0, -0.048, -0.084), (0.011, 0.009, 0.004, 0.0, 0.0, 0.004)),
        geoms=(
            Cylinder(
                0.0555,
                0.1525,
                pos=(0.0, -0.11, -0.248),
                quat=(0.707106781186546, 0.0, 0.707106781186549, 0.0),
            ),
            Cylinder(0.067, 0.26, pos=(0.005, -0.015, -0.08)),
            Box(
                (0.05, 0.035, 0.036),
                pos=(0.004, -0.064, -0.247),
                quat=(0.865323941622941, 0.501213004673798, 0.0, 0.0),
            ),
        ),
    ),
    Body(  # r_clav, locked joint r_arm_shz at 0.0 rad
        name="r_clav",
        parent="utorso",
        pos=(0.1406, -0.2256, 0.4776),
        inertial=Inertial(4.466, (0.0, -0.048, -0.084), (0.011, 0.009, 0.004, 0.0, 0.0, 0.004)),
        geoms=(
            Cylinder(
                0.0555,
                0.1525,
                pos=(0.0, -0.11, -0.248),
                quat=(0.707106781186546, 0.0, 0.707106781186549, 0.0),
            ),
            Cylinder(0.067, 0.26, pos=(0.005, -0.015, -0.08)),
            Box(
                (0.05, 0.035, 0.036),
                pos=(0.004, -0.064, -0.247),
                quat=(0.865323941622941, 0.501213004673798, 0.0, 0.0),
            ),
        ),
    ),
    Body(  # r_lleg
        name="r_lleg",
        parent="r_uleg",
        pos=(-0.05, 0.0, -0.374),
        joint=_sagittal("r_leg_kny", axis=(0.0, 1.0, 0.0), damping=0.2),
        inertial=Inertial(4.515, (0.001, 0.0, -0.187), (0.077, 0.076, 0.01, 0.0, -0.003, 0.0)),
        geoms=(
            Cylinder(
                0.07,
                0.4,
                pos=(0.02, -0.00295, -0.182),
                quat=(0.998750260394966, 0.0, 0.049979169270678, 0.0),
            ),
        ),
    ),
    Body(  # l_talus
        name="l_talus",
        parent="l_lleg",
        pos=(0.0, 0.0, -0.422),
        joint=_sagittal("l_leg_aky", axis=(0.0, 1.0, 0.0), damping=0.1),
        inertial=Inertial(
            0.125, (0.0, 0.0, 0.0), (1.01674e-05, 8.42775e-06, 1.30101e-05, 0.0, 0.0, 0.0)
        ),
        geoms=(
            Cylinder(
                0.010181,
                0.029542,
                pos=(0.0, 0.0, 0.0),
                quat=(0.707106781186546, 0.0, 0.707106781186549, 0.0),
            ),
            Cylinder(
                0.010348,
                0.010059,
                pos=(0.0, 0.0, 0.0),
                quat=(0.707106781186546, 0.707106781186549, 0.0, 0.0),
            ),
        ),
    ),
    Body(  # l_scap, locked joint l_arm_shx at -1.3 rad
        name="l_scap",
        parent="l_clav",
        pos=(0.0, -0.11, -0.245),
        quat=(0.796083798549056, 0.60518640573604, 0.0, 0.0),
        inertial=Inertial(3.899, (0.0, 0.0, 0.0), (0.00319, 0.00583, 0.00583, 0.0, 0.0, 0.0)),
        geoms=(
            Cylinder(
                0.057,
                0.105,
                pos=(-0.005, -0.115, -0.014),
                quat=(0.707106781186546, 0.707106781186549, 0.0, 0.0),
            ),
            Box((0.08, 0.085, 0.04), pos=(-0.005, -0.075, -0.015)),
            Box(
                (0.01, 0.0145, 0.009),
                pos=(0.076, -0.0615, 0.0128),
                quat=(0.431176516798666, 0.902267594099095, 0.0, 0.0),
            ),
            Box(
                (0.014, 0.045, 0.025),
                pos=(-0.075, 0.015, 0.019),
                quat=(0.877582561890373, 0.479425538604203, 0.0, 0.0),
            ),
        ),
    ),
    Body(  # r_scap, locked joint r_arm_shx at 1.3 rad
        name="r_scap",
        parent="r_clav",
        pos=(0.0, -0.11, -0.245),
        quat=(0.796083798549056, 0.60518640573604, 0.0, 0.0),
        inertial=Inertial(3.899, (0.0, 0.0, 0.0), (0.00319, 0.00583, 0.00583, 0.0, 0.0, 0.0)),
        geoms=(
            Cylinder(
                0.057,
                0.105,
                pos=(-0.005, -0.115, -0.014),
                quat=(0.707106781186546, 0.707106781186549, 0.0, 0.0),
            ),
            Box((0.08, 0.085, 0.04), pos=(-0.005, -0.075, -0.015)),
            Box(
                (0.01, 0.0145, 0.009),
                pos=(0.076, -0.0615, 0.0128),
                quat=(0.431176516798666, 0.902267594099095, 0.0, 0.0),
            ),
            Box(
                (0.014, 0.045, 0.025),
                pos=(-0.075, 0.015, 0.019),
                quat=(0.877582561890373, 0.479425538604203, 0.0, 0.0),
            ),
        ),
    ),
    Body(  # r_talus
        name="r_talus",
        parent="r_lleg",
        pos=(0.0, 0.0, -0.422),
        joint=_sagittal("r_leg_aky", axis=(0.0, 1.0, 0.0), damping=0.1),
        inertial=Inertial(
            0.125, (0.0, 0.0, 0.0), (1.01674e-05, 8.42775e-06, 1.30101e-05, 0.0, 0.0, 0.0)
        ),
        geoms=(
            Cylinder(
                0.010181,
                0.029542,
                pos=(0.0, 0.0, 0.0),
                quat=(0.707106781186546, 0.0, 0.707106781186549, 0.0),
            ),
            Cylinder(
                0.010348,
                0.010059,
                pos=(0.0, 0.0, 0.0),
                quat=(0.707106781186546, 0.707106781186549, 0.0, 0.0),
            ),
        ),
    ),
    Body(  # l_foot, locked joint l_leg_akx at 0.0 rad
        name="l_foot",
        parent="l_talus",
        pos=(0.0, 0.0, 0.0),
        inertial=Inertial(2.41, (0.027, 0.0, -0.067), (0.002, 0.007, 0.008, 0.0, 0.0, 0.0)),
        geoms=(
            Box((0.1135, 0.0669435, 0.025), pos=(0.023, 0.0, -0.049119)),
            Box((0.05, 0.04, 0.01), pos=(0.1225, 0.0, -0.0641)),
        ),
    ),
    Body(  # l_uarm, locked joint l_arm_ely at 0.0 rad
        name="l_uarm",
        parent="l_scap",
        pos=(0.0, -0.187, -0.016),
        inertial=Inertial(4.386, (0.0, 0.065, 0.0), (0.00656, 0.00358, 0.00656, 0.0, 0.0, 0.0)),
        geoms=(
            Cylinder(
                0.065,
                0.11,
                pos=(0.0, -0.035, 0.0),
                quat=(0.707105482511236, 0.707108079859474, 0.0, 0.0),
            ),
            Cylinder(
                0.047,
                0.142,
                pos=(-0.005, -0.111, 0.017),
                quat=(0.707105482511236, 0.0, 0.707108079859474, 0.0),
            ),
            Box(
                (0.025, 0.035, 0.075),
                pos=(-0.001, -0.043, 0.01),
                quat=(0.707106781186546, 0.0, 0.707106781186549, 0.0),
            ),
        ),
    ),
    Body(  # r_uarm, locked joint r_arm_ely at 0.0 rad
        name="r_uarm",
        parent="r_scap",
        pos=(0.0, -0.187, -0.016),
        inertial=Inertial(4.386, (0.0, 0.065, 0.0), (0.00656, 0.00358, 0.00656, 0.0, 0.0, 0.0)),
        geoms=(
            Cylinder(
                0.065,
                0.11,
                pos=(0.0, -0.035, 0.0),
                quat=(0.707105482511236, 0.707108079859474, 0.0, 0.0),
            ),
            Cylinder(
                0.047,
                0.142,
                pos=(-0.005, -0.111, 0.017),
                quat=(0.707105482511236, 0.0, 0.707108079859474, 0.0),
            ),
            Box(
                (0.025, 0.035, 0.075),
                pos=(-0.001, -0.043, 0.01),
                quat=(0.707106781186546, 0.0, 0.707106781186549, 0.0),
            ),
        ),
    ),
    Body(  # r_foot, locked joint r_leg_akx at 0.0 rad
        name="r_foot",
        parent="r_talus",
        pos=(0.0, 0.0, 0.0),
        inertial=Inertial(2.41, (0.027, 0.0, -0.067), (0.002, 0.007, 0.008, 0.0, 0.0, 0.0)),
        geoms=(
            Box((0.1135, 0.0669435, 0.025), pos=(0.023, 0.0, -0.049119)),
            Box((0.05, 0.04, 0.01), pos=(0.1225, 0.0, -0.0641)),
        ),
    ),
    Body(  # l_larm, locked joint l_arm_elx at 0.0 rad
        name="l_larm",
        parent="l_uarm",
        pos=(0.0, -0.119, 0.0092),
        inertial=Inertial(3.248, (0.0, 0.0, 0.0), (0.00265, 0.00446, 0.00446, 0.0, 0.0, 0.0)),
        geoms=(
            Cylinder(
                0.045,
                0.125,
                pos=(0.001, -0.127, 0.0),
                quat=(0.707106781186546, 0.707106781186549, 0.0, 0.0),
            ),
            Box((0.0675, 0.075, 0.03), pos=(0.001, -0.051, 0.0)),
        ),
    ),
    Body(  # r_larm, locked joint r_arm_elx at 0.0 rad
        name="r_larm",
        parent="r_uarm",
        pos=(0.0, -0.119, 0.0092),
        inertial=Inertial(3.248, (0.0, 0.0, 0.0), (0.00265, 0.00446, 0.00446, 0.0, 0.0, 0.0)),
        geoms=(
            Cylinder(
                0.045,
                0.125,
                pos=(0.001, -0.127, 0.0),
                quat=(0.707106781186546, 0.707106781186549, 0.0, 0.0),
            ),
            Box((0.0675, 0.075, 0.03), pos=(0.001, -0.051, 0.0)),
        ),
    ),
    Body(  # l_ufarm, locked joint l_arm_wry at 0.0 rad
        name="l_ufarm",
        parent="l_larm",
        pos=(0.0, -0.187, -0.0092),
        quat=(-1.03e-13, 0.0, 1.0, 0.0),
        inertial=Inertial(4.386, (0.0, 0.065, 0.0), (0.00656, 0.00358, 0.00656, 0.0, 0.0, 0.0)),
        geoms=(
            Cylinder(
                0.045,
                0.125,
                pos=(0.0, -0.13, 0.004),
                quat=(0.707105482511236, 0.0, 0.707108079859474, 0.0),
            ),
            Box((0.0675, 0.05, 0.0225), pos=(0.001, -0.053, -0.002)),
        ),
    ),
    Body(  # r_ufarm, locked joint r_arm_wry at 0.0 rad
        name="r_ufarm",
        parent="r_larm",
        pos=(0.0, -0.187, -0.0092),
        inertial=Inertial(4.386, (0.0, 0.065, 0.0), (0.00656, 0.00358, 0.00656, 0.0, 0.0, 0.0)),
        geoms=(
            Cylinder(
                0.045,
                0.125,
                pos=(0.0, -0.13, 0.004),
                quat=(0.707105482511236, 0.0, 0.707108079859474, 0.0),
            ),
            Box((0.0675, 0.05, 0.0225), pos=(0.001, -0.053, -0.002)),
        ),
    ),
    Body(  # l_lfarm, locked joint l_arm_wrx at 0.0 rad
        name="l_lfarm",
        parent="l_ufarm",
        pos=(0.0, -0.119, 0.0092),
        inertial=Inertial(2.509, (0.0, 0.0, 0.0), (0.00265, 0.00446, 0.00446, 0.0, 0.0, 0.0)),
        geoms=(
            Cylinder(
                0.03,
                0.05,
                pos=(0.001, -0.1, -0.01),
                quat=(0.707106781186546, 0.707106781186549, 0.0, 0.0),
            ),
            Box((0.065, 0.045, 0.035), pos=(0.001, -0.05, -0.01)),
        ),
    ),
    Body(  # r_lfarm, locked joint r_arm_wrx at 0.0 rad
        name="r_lfarm",
        parent="r_ufarm",
        pos=(0.0, -0.119, 0.0092),
        inertial=Inertial(2.509, (0.0, 0.0, 0.0), (0.00265, 0.00446, 0.00446, 0.0, 0.0, 0.0)),
        geoms=(
            Cylinder(
                0.03,
                0.05,
                pos=(0.001, -0.1, -0.01),
                quat=(0.707106781186546, 0.707106781186549, 0.0, 0.0),
            ),
            Box((0.065, 0.045, 0.035), pos=(0.001, -0.05, -0.01)),
        ),
    ),
    Body(  # l_hand, locked joint l_arm_wry2 at 0.0 rad
        name="l_hand",
        parent="l_lfarm",
        pos=(0.0, 0.0, 0.0),
        quat=(-1.03e-13, 0.0, 1.0, 0.0),
        inertial=Inertial(1.0, (0.0, 0.0, 0.0), (0.0001, 0.0001, 0.0001, 0.0, 0.0, 0.0)),
        geoms=(Sphere(0.03, pos=(0.0, -0.15, 0.01)),),
    ),
    Body(  # r_hand, locked joint r_arm_wry2 at 0.0 rad
        name="r_hand",
        parent="r_lfarm",
        pos=(0.0, 0.0, 0.0),
        inertial=Inertial(1.0, (0.0, 0.0, 0.0), (0.0001, 0.0001, 0.0001, 0.0, 0.0, 0.0)),
        geoms=(Sphere(0.03, pos=(0.0, -0.15, -0.01)),),
    ),
)
# Total mass 182.417 kg.
# --- end generated ---


ATLAS = RobotDescription(
    name="atlas",
    bodies=BODIES,
    actuators=tuple(
        PDActuator(
            joint=j,
            kp=GAINS[j.rsplit("_", 1)[1]][0],
            kd=GAINS[j.rsplit("_", 1)[1]][1],
            effort=URDF_EFFORT[j],
        )
        for j in SAGITTAL_JOINTS
    ),
    sagittal_joints=SAGITTAL_JOINTS,
    feet=("r_foot", "l_foot"),
    control_dt=CONTROL_DT,
    substeps=SUBSTEPS,
    friction=FRICTION,
    self_collision=True,
    planar_joint_names=("boom_x", "boom_z", "boom_pitch"),
    source="atlas_v4_with_multisense.urdf (Atlas v4, roboschool 1.0.49)",
)

ATLAS_TASK = WalkTaskConfig(
    reward=DefaultRewardParams(alive_height=0.6, alive_max_pitch=1.0, joints_at_limit_cost=-0.2),
    reset_noise=0.02,
    reset_joint_pos=RESET_POSE,
    max_episode_steps=1000,
    # hip → knee 0.374, knee → ankle 0.422, ankle → sole 0.0741 m (the frames above)
    leg_length=0.870,
)


# --- v1: the authors' Webots robot's actuation and task ------------------------------
# Source: hzm2016/SAC-AWMP at 72effa9, code/webots/atlas_boom/controllers/rl/gym_webots.py
# and worlds/atlas_change_foot.wbt (read for facts; nothing of it is copied).

#: ``maxTorque`` of the world's leg pitch motors (LLegLhy / LLegKny / LLegUay and the right
#: ones), N m.
WEBOTS_MAX_TORQUE = {"hpy": 260.0, "kny": 220.0, "aky": 220.0}
#: Webots' default ``controlPID`` P (the world sets none), 1/s, and the motors'
#: ``maxVelocity``, rad/s.
WEBOTS_SERVO_GAIN = 10.0
WEBOTS_MAX_VELOCITY = 12.0
#: The authors' reset: every motor at 0, the robot at its initial pose, no noise. At q = 0
#: with the pelvis at PELVIS_HEIGHT the soles are 1.9 mm above the floor (the world puts the
#: GPS, in the pelvis, at 0.9345 m) and the centre of mass is 6 mm ahead of the ankles.
V1_RESET_POSE = (0.0,) * 6

ATLAS_V1 = dataclasses.replace(
    ATLAS,
    actuators=tuple(
        ServoActuator(
            joint=j,
            max_torque=WEBOTS_MAX_TORQUE[j.rsplit("_", 1)[1]],
            gain=WEBOTS_SERVO_GAIN,
            max_velocity=WEBOTS_MAX_VELOCITY,
        )
        for j in SAGITTAL_JOINTS
    ),
)

ATLAS_V1_TASK = WalkTaskConfig(
    reward=DefaultRewardParams(
        # the GPS height (pelvis) > 0.5 m and |pitch| < 1 rad, as gym_webots.alive_bonus
        alive_height=0.5,
        alive_max_pitch=1.0,
        joints_at_limit_cost=-0.2,
        # gym_webots sets feet_collision_cost = 0 (it has no self-collision sensor)
        feet_collision_cost=0.0,
        electricity="webots",
    ),
    reset_noise=0.0,
    reset_joint_pos=V1_RESET_POSE,
    max_episode_steps=1000,
    leg_length=ATLAS_TASK.leg_length,
)


def atlas_v0() -> RobotModel:
    """Atlas-v0: the PD-controlled Atlas of bipedbench's first release (unchanged)."""
    return RobotModel(ATLAS, ATLAS_TASK)


def atlas_v1() -> RobotModel:
    """Atlas-v1: v0's robot with the authors' Webots servos, torque limits, reset, alive
    rule and electricity (``BipedEnv``'s docstring, "Atlas v1")."""
    return RobotModel(ATLAS_V1, ATLAS_V1_TASK, sim_settings="webots")
