"""Live parity of ``bipedbench/Walker2d-pybullet-v2`` with Roboschool's walker: the table
(the machinery is :mod:`benchmarks.lib.roboschool_parity`, which says what it needs)::

    python -m benchmarks.experiments.roboschool_parity --write
    python -m benchmarks.experiments.roboschool_parity --check   # the test's few episodes

``--check`` exits 1 naming each paired episode that is not the same simulation (joint angles
and speeds to the last bit, the same length, every reward term within 1e-4), and 2 when
pybullet_envs cannot run here.

Target: |paired return difference| ≤ 0.1 per policy; the independent mean random and zero
returns within one standard error of each other.
"""

from __future__ import annotations

import argparse
import math
import platform
import sys

import numpy as np

from benchmarks.lib.roboschool_parity import (
    BIPEDBENCH_ID,
    POLICIES,
    ROBOSCHOOL_ID,
    Episode,
    PairedRow,
    independent,
    mean_se,
    paired_rows,
    roboschool_available,
)


def _fmt_terms(eps: list[Episode]) -> str:
    mean = np.mean([e.terms for e in eps], axis=0)
    return " / ".join(f"{v:.2f}" for v in mean[:4])


def report(rows: list[PairedRow], indep: dict[str, tuple[list[Episode], list[Episode]]]) -> str:
    """The RESULTS.md section."""
    lines = [
        "| policy | paired episodes | median \\|Δ return\\| | mean \\|Δ return\\| "
        "| max \\|Δ return\\| | episodes over 0.1 | max Δ length | max \\|Δ obs\\| "
        "| max \\|Δ joint state\\| "
        "| Roboschool: length, return (alive / progress / electricity / limits) "
        "| bipedbench v2: length, return (terms) |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        rs_len = np.mean([e.length for e in r.roboschool])
        bb_len = np.mean([e.length for e in r.bipedbench])
        rs_ret = np.mean([e.total for e in r.roboschool])
        bb_ret = np.mean([e.total for e in r.bipedbench])
        lines.append(
            f"| {r.policy} | {r.episodes} | {r.median_return_diff:.4f} | {r.mean_return_diff:.4f} "
            f"| {r.max_return_diff:.4f} | {r.over_tolerance} | {r.max_length_diff} "
            f"| {r.max_obs_diff:.2g} | {r.max_joint_diff:.2g} "
            f"| {rs_len:.1f}, {rs_ret:.2f} ({_fmt_terms(r.roboschool)}) "
            f"| {bb_len:.1f}, {bb_ret:.2f} ({_fmt_terms(r.bipedbench)}) |"
        )
    lines += [
        "",
        "Independent seeds (each env's own seeded resets 0…n−1; mean ± standard error):",
        "",
        "| policy | episodes per env | Roboschool return | bipedbench v2 return "
        "| difference / its SE | mean \\|q̇\\| hip / knee / ankle (rad/s), Roboschool vs v2 |",
        "|---|---|---|---|---|---|",
    ]
    for name, (theirs, ours) in indep.items():
        m_rs, se_rs = mean_se([e.total for e in theirs])
        m_bb, se_bb = mean_se([e.total for e in ours])
        z = (m_bb - m_rs) / math.hypot(se_rs, se_bb)
        speed_rs = np.mean([e.joint_speed for e in theirs], axis=0)
        speed_bb = np.mean([e.joint_speed for e in ours], axis=0)
        speeds = (
            " / ".join(f"{v:.1f}" for v in speed_rs)
            + " vs "
            + " / ".join(f"{v:.1f}" for v in speed_bb)
        )
        lines.append(
            f"| {name} | {len(theirs)} | {m_rs:.2f} ± {se_rs:.2f} | {m_bb:.2f} ± {se_bb:.2f} "
            f"| {z:+.2f} | {speeds} |"
        )
    return "\n".join(lines)


def _paired_summary(rows: list[PairedRow]) -> str:
    """What the paired table says, counted from it."""
    pairs = [(o, t) for r in rows for o, t in zip(r.bipedbench, r.roboschool, strict=True)]
    same_length = sum(o.length == t.length for o, t in pairs)
    joints = max(r.max_joint_diff for r in rows)
    worst = max(r.max_return_diff for r in rows)
    obs = max(r.max_obs_diff for r in rows)
    identical = (
        "the two simulations are identical to the last bit"
        if joints == 0.0
        else f"the joint states differ by up to {joints:.2g}"
    )
    return (
        f"Over {len(pairs)} paired episodes {identical} (joint angles and speeds, every "
        f"step); {same_length} have the same length; the largest \\|Δ return\\| is "
        f"{worst:.2g} and the largest \\|Δ obs\\| {obs:.2g}: rewards and observations are "
        "computed from the same state by different code, which rounds differently."
    )


#: The paired episodes per policy that ``--check`` runs (the test's).
CHECK_EPISODES = {"random": 3, "zero": 2, "const +0.3": 2, "const +1": 1, "sine": 1}


def check() -> int:
    """The paired episodes of :data:`CHECK_EPISODES`; 0 when each is the same simulation."""
    failures = []
    rows = paired_rows(CHECK_EPISODES)
    for row in rows:
        if row.max_joint_diff != 0.0:
            failures.append(f"{row.policy}: joint states differ by {row.max_joint_diff:.3g}")
        if row.max_length_diff != 0:
            failures.append(f"{row.policy}: lengths differ by {row.max_length_diff}")
        if row.max_return_diff > 1e-4:
            failures.append(f"{row.policy}: returns differ by {row.max_return_diff:.3g}")
        for theirs, ours in zip(row.roboschool, row.bipedbench, strict=True):
            worst = float(np.max(np.abs(np.asarray(ours.terms) - np.asarray(theirs.terms))))
            if worst > 1e-4:
                failures.append(f"{row.policy}: a reward term differs by {worst:.3g}")
    for failure in failures:
        print(failure)
    episodes = sum(r.episodes for r in rows)
    print(f"parity: {episodes} paired episodes, {len(failures)} failure(s)")
    return 1 if failures else 0


START = "<!-- roboschool_parity:start -->"
END = "<!-- roboschool_parity:end -->"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--paired", type=int, default=20, help="Paired episodes per policy.")
    parser.add_argument(
        "--independent", type=int, default=400, help="Independent episodes per env and policy."
    )
    parser.add_argument("--write", action="store_true", help="Update benchmarks/RESULTS.md.")
    parser.add_argument(
        "--check", action="store_true", help="Only the test's paired episodes; exit 1 on a miss."
    )
    args = parser.parse_args()
    reason = roboschool_available()
    if reason is not None:
        print(
            f"pybullet_envs' {ROBOSCHOOL_ID} is not available here ({reason}); "
            "see the install lines at the top of benchmarks/lib/roboschool_parity.py",
            file=sys.stderr,
        )
        raise SystemExit(2)
    if args.check:
        raise SystemExit(check())
    rows = paired_rows(dict.fromkeys(POLICIES, args.paired))
    indep = {p: independent(p, args.independent) for p in ("random", "zero")}
    table = report(rows, indep)
    print(table)
    if args.write:
        from benchmarks.lib.results_file import update_results

        section = (
            f"{START}\n## Roboschool parity: Walker2d-pybullet-v2 vs pybullet_envs' "
            f"{ROBOSCHOOL_ID}\n\n"
            f"Command: `python -m benchmarks.experiments.roboschool_parity --paired {args.paired} "
            f"--independent {args.independent} --write`. {BIPEDBENCH_ID} with "
            '`joint_ranges="roboschool"` and pybullet_envs (gym 0.23.1) in one process, '
            f"pybullet {pybullet_version()}, Python {platform.python_version()}. Paired: "
            "bipedbench starts from the joint angles Roboschool's seeded reset drew (seeds "
            f"0…{args.paired - 1}) and both get the same actions; Δ = bipedbench − Roboschool; "
            "\\|Δ obs\\| is over the steps both are running (a foot contact flag that "
            "differs counts 1). Random actions are uniform in [−1, 1]; sine: legs in "
            "anti-phase at 1 Hz, amplitude 0.6. Target: \\|Δ return\\| ≤ 0.1 per "
            "policy; independent means within one standard error.\n\n"
            f"{table}\n\n"
            f"{_paired_summary(rows)} The independent-seed means (each env's own resets) "
            "are two samples of the same distribution and differ by their sampling error.\n"
            f"{END}"
        )
        print(f"wrote {update_results(section, START, END)}")


def pybullet_version() -> str:
    from importlib.metadata import version

    return version("pybullet")


if __name__ == "__main__":
    main()
