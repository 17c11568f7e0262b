"""Atlas-v2's soft contact on each simulator, against Webots' spring and damper.

Webots' default contact (softERP 0.2, softCFM 0.001 at its 4 ms step) is a spring of
5 × 10⁴ N/m and a damper of 800 N s/m per contact point. PyBullet takes both per point
(``contactStiffness`` / ``contactDamping``) and a restitution above a velocity threshold;
MuJoCo has neither per-point springs nor restitution, and gets the stance's equivalent
(``mujoco_backend.soft_contact_attributes``). This drops Atlas-v2 at q = 0 (servos holding)
from its reset height and from 2 cm above it, and reports what each simulator does with it::

    python -m benchmarks.experiments.atlas_v2_contact --write

For reference, ODE with 8 points under the feet: a static sag of 66 kg · g / (8 · 5 × 10⁴)
= 1.6 mm, a natural frequency of 77.9 rad/s and a damping ratio of 0.62.
"""

from __future__ import annotations

import argparse
import dataclasses

import numpy as np

from bipedbench.backends import make_backend
from bipedbench.robots.atlas_v2 import ATLAS_V2, PELVIS_HEIGHT, atlas_v2

START, END = "<!-- atlas_v2_contact:start -->", "<!-- atlas_v2_contact:end -->"
#: The pelvis height at which the soles touch the floor at q = 0, m.
SOLE_DOWN = 0.935


def drop(backend: str, extra: float, steps: int = 250) -> np.ndarray:
    """The soles' height (mm; < 0: into the floor) over ``steps`` control steps after a drop
    from ``extra`` m above the reset height, holding q = 0."""
    root = ATLAS_V2.bodies[0]
    raised = dataclasses.replace(root, pos=(0.0, 0.0, PELVIS_HEIGHT + extra))
    robot = dataclasses.replace(ATLAS_V2, bodies=(raised, *ATLAS_V2.bodies[1:]))
    mid, half = robot.joint_range_scale()
    hold = np.clip(-mid / half, -1, 1)
    sim = make_backend(backend, robot, atlas_v2().sim_settings)
    try:
        sim.reset(np.zeros(6))
        return np.array([1000 * (sim.step(hold).torso_pos[2] - SOLE_DOWN) for _ in range(steps)])
    finally:
        sim.close()


def report() -> str:
    lines = [
        "| simulator | at rest after 1 s (mm) | dropped 2 cm: deepest (mm) | at (ms) "
        "| rebound above the rest height afterwards (mm) |",
        "|---|---:|---:|---:|---:|",
    ]
    for backend in ("mujoco", "pybullet"):
        rest = drop(backend, 0.0)[-1]
        fall = drop(backend, 0.02)
        deepest = int(np.argmin(fall))
        rebound = fall[deepest:].max() - fall[-1]
        lines.append(
            f"| {backend} | {rest:.2f} | {fall[deepest]:.2f} | {4 * (deepest + 1)} "
            f"| {rebound:.2f} |"
        )
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--write", action="store_true", help="Update benchmarks/results/atlas.md.")
    args = parser.parse_args()
    table = report()
    print(table)
    if args.write:
        from benchmarks.lib.results_file import update_results

        section = (
            f"{START}\n## Atlas-v2's soft contact on each simulator\n\n"
            "Command: `python -m benchmarks.experiments.atlas_v2_contact --write`. Atlas-v2 "
            "holding q = 0 (its servos), released at its reset height (the world's 0.9345 m "
            "pelvis: the soles 0.5 mm into the floor) and 2 cm above it; the soles' height "
            "from the pelvis (0.935 m above them at q = 0). ODE's 8 stance points of Webots' "
            "spring and damper would give a 1.6 mm sag, 77.9 rad/s and a damping ratio of "
            "0.62. PyBullet has the per-point spring and damper and Webots' restitution; "
            "MuJoCo matches the stance's frequency and damping, but its soft constraint "
            "feels only (1 − d) of the load, so it hardly sags, and it has no restitution.\n\n"
            f"{table}\n{END}"
        )
        print(f"wrote {update_results(section, START, END)}")


if __name__ == "__main__":
    main()
