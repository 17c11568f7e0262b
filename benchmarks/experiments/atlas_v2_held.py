"""What Atlas-v2's held motors would have to hold: the case for locking them.

The authors' world sets ten motors (back, neck, hip yaw and roll, ankle roll) to 0 at reset and
never commands them again, so each holds 0 as a Webots position servo: a velocity constraint
bounded by its ``maxTorque``. Atlas-v2 makes those joints rigid. A servo of that kind holds
its joint still exactly while the load stays under its torque (the constraint is then not
saturated), so locking is the same wherever the load never reaches it.

This measures that load on MuJoCo with every held joint locked, each a weld between two bodies
(``ATLAS_V2`` keeps one body per Webots ODE body): the torque about the motor's axis at its
anchor of the interaction force between the two bodies (``cfrc_int`` after
``mj_rnePostConstraint``), at every control step, over episodes of three regimes — holding
q = 0, uniform random actions, and TD3's exploration of the reset pose (N(0, 0.2) on the
held pose's action) — each to its fall or its 1000 steps. The motors whose load exceeds their
torque are the ones Atlas-v2 simulates as servos (``atlas_v2.SERVO_HELD``); for those, the
fraction of steps their servo saturates in Atlas-v2 itself follows::

    python -m benchmarks.experiments.atlas_v2_held --episodes 5 --write
"""

from __future__ import annotations

import argparse
import dataclasses

import mujoco
import numpy as np

from bipedbench.backends import make_backend
from bipedbench.envs.biped_env import BipedEnv
from bipedbench.robots.atlas_v2 import ATLAS_V2, HELD_MOTORS, SERVO_HELD, atlas_v2

#: Atlas-v2 with every held motor's joint locked (no servo): what the load is measured on.
LOCKED = dataclasses.replace(
    ATLAS_V2,
    bodies=tuple(
        dataclasses.replace(b, joint=None) if b.joint and b.joint.name in SERVO_HELD else b
        for b in ATLAS_V2.bodies
    ),
    held_servos=(),
)

START, END = "<!-- atlas_v2_held:start -->", "<!-- atlas_v2_held:end -->"


def held_torques(sim) -> np.ndarray:
    """(motors,) the torque each held motor would apply now, about its axis, N m."""
    m, d = sim.physics.model.ptr, sim.physics.data.ptr
    mujoco.mj_rnePostConstraint(m, d)
    names = sim.physics.model
    out = []
    for body, axis, _ in HELD_MOTORS.values():
        b = names.name2id(body, "body")
        root = m.body_rootid[b]
        torque, force = d.cfrc_int[b, :3], d.cfrc_int[b, 3:]
        # cfrc_int is a spatial force about the tree's centre of mass: move it to the anchor
        anchor = d.xpos[b]
        moment = torque + np.cross(d.subtree_com[root] - anchor, force)
        axis_world = d.xmat[b].reshape(3, 3) @ np.asarray(axis)
        out.append(float(moment @ axis_world))
    return np.array(out)


def regime_actions(name: str, rng: np.random.Generator, hold: np.ndarray) -> np.ndarray:
    if name == "hold q = 0":
        return hold
    if name == "random":
        return rng.uniform(-1, 1, 6)
    return np.clip(hold + rng.normal(0.0, 0.2, 6), -1, 1)  # TD3's σ = 0.2 around the hold


REGIMES = ("hold q = 0", "random", "hold + N(0, 0.2)")


def _fallen(state, alive_height: float = 0.5) -> bool:
    """Atlas-v2's alive rule (the pelvis above 0.5 m, |pitch| < 1 rad), broken."""
    return state.torso_pos[2] <= alive_height or abs(state.torso_rpy[1]) >= 1.0


def measure(episodes: int) -> dict[str, dict]:
    """Per regime: the held loads with every held joint locked, and the fraction of steps
    each of Atlas-v2's servo-held motors saturates."""
    mid, half = ATLAS_V2.joint_range_scale()
    hold = np.clip(-mid / half, -1, 1)
    settings = atlas_v2().sim_settings
    out: dict[str, dict] = {}
    for regime in REGIMES:
        sim = make_backend("mujoco", LOCKED, settings)
        rows = []
        for episode in range(episodes):
            rng = np.random.default_rng(episode)
            sim.reset(np.zeros(6))
            for _ in range(1000):
                state = sim.step(regime_actions(regime, rng, hold))
                rows.append(held_torques(sim))
                if _fallen(state):
                    break
        sim.close()
        env, saturated = BipedEnv("atlas", "mujoco", "v2"), []
        limits = np.array([s.max_torque for s in ATLAS_V2.held_servos])
        for episode in range(episodes):
            rng = np.random.default_rng(episode)
            env.reset(seed=episode)
            for _ in range(1000):
                *_, terminated, _, _ = env.step(regime_actions(regime, rng, hold))
                saturated.append(env.backend.held_servos()[1] >= limits * (1 - 1e-6))
                if terminated:
                    break
        env.close()
        load = np.abs(np.array(rows))
        out[regime] = {"steps": len(rows), "max": load.max(0), "p99": np.percentile(load, 99, 0),
                       "over": (load > _limits()).mean(0), "servo_steps": len(saturated),
                       "saturated": np.mean(saturated, axis=0)}  # fmt: skip
    return out


def _limits() -> np.ndarray:
    return np.array([v[2] for v in HELD_MOTORS.values()])


def report(result: dict) -> str:
    motors = list(HELD_MOTORS)
    limits = _limits()
    lines = [
        "Locked: the load, N m, max / 99th percentile / fraction of steps over the torque.",
        "",
        "| held motor (maxTorque, N m) | "
        + " | ".join(f"{r} ({result[r]['steps']} steps)" for r in REGIMES)
        + " |",
        "|---|" + "---:|" * len(REGIMES),
    ]
    for i, name in enumerate(motors):
        cells = [
            f"{result[r]['max'][i]:.1f} / {result[r]['p99'][i]:.1f} / {result[r]['over'][i]:.0%}"
            for r in REGIMES
        ]
        lines.append(f"| {name} ({limits[i]:g}) | " + " | ".join(cells) + " |")
    lines += [
        "",
        "Atlas-v2 as built (those two held by servos): the fraction of steps each saturates.",
        "",
        "| servo-held motor | "
        + " | ".join(f"{r} ({result[r]['servo_steps']} steps)" for r in REGIMES)
        + " |",
        "|---|" + "---:|" * len(REGIMES),
    ]
    for i, servo in enumerate(ATLAS_V2.held_servos):
        cells = [f"{result[r]['saturated'][i]:.0%}" for r in REGIMES]
        lines.append(f"| {servo.joint} ({servo.max_torque:g}) | " + " | ".join(cells) + " |")
    over = {r: [motors[i] for i in np.flatnonzero(result[r]["max"] > limits)] for r in REGIMES}
    lines.append("")
    for r in REGIMES:
        lines.append(
            f"- {r}: "
            + (
                "every held load stays under its motor's torque"
                if not over[r]
                else f"over the torque at some step: {', '.join(over[r])}"
            )
        )
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--episodes", type=int, default=5)
    parser.add_argument("--write", action="store_true", help="Update benchmarks/results/atlas.md.")
    args = parser.parse_args()
    table = report(measure(args.episodes))
    print(table)
    if args.write:
        from benchmarks.lib.results_file import update_results

        section = (
            f"{START}\n## Atlas-v2's held motors: what locking them assumes\n\n"
            f"Command: `python -m benchmarks.experiments.atlas_v2_held --episodes "
            f"{args.episodes} --write`. Atlas-mujoco-v2, the torque about each held motor's "
            "axis at its anchor of the interaction force between its two bodies (MuJoCo's "
            "`cfrc_int`), at every control step, episodes to their fall or 1000 steps. A "
            "Webots position servo holds its joint still while its load stays under its "
            "`maxTorque`, so locking the joint is the same where the load does not reach it.\n\n"
            f"{table}\n{END}"
        )
        print(f"wrote {update_results(section, START, END)}")


if __name__ == "__main__":
    main()
