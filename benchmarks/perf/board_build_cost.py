"""What a board build with nothing new costs, and what starting the command line costs.

Times, each in a fresh interpreter, ``bipedbench --help``, ``import bipedbench.cli`` and a warm
``bipedbench leaderboard build`` (every verification already in ``OUT``'s cache: build it once
first), the build split into its phases: importing the command line, reading the archives and
the cache (``load_entries``), the statistics (rliable: ``_rliable``,
``_probability_of_improvement``), the figures (``_interval_figure``, ``_profile_figure``) and
the rest (tables, pages); a phase's lazy imports count in it. Medians of ``--repeat`` runs.
``--code DIR`` times another checkout of the package instead (e.g. ``git archive COMMIT | tar
-x -C DIR``): the phases are wrapped by name, so older code is timed the same way.

    python -m benchmarks.perf.board_build_cost --out /tmp/board
    python -m benchmarks.perf.board_build_cost --out /tmp/board-old --code /tmp/bb-old
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
HEAVY = ("torch", "mujoco", "pybullet", "dm_control", "matplotlib", "rliable", "scipy")
PHASES = {
    "archives and cache": ["load_entries"],
    "statistics": ["_rliable", "_probability_of_improvement"],
    "figures": ["_interval_figure", "_profile_figure"],
}
_BUILD = r"""
import json, sys, time
started = time.perf_counter()
from bipedbench.cli import app
spent = {"import": time.perf_counter() - started}
from bipedbench.leaderboard import build

def timed(phase, fn):
    def wrapper(*args, **kwargs):
        t = time.perf_counter()
        try:
            return fn(*args, **kwargs)
        finally:
            spent[phase] = spent.get(phase, 0.0) + time.perf_counter() - t
    return wrapper

for phase, names in PHASES.items():
    spent.setdefault(phase, 0.0)
    for name in names:
        if hasattr(build, name):
            setattr(build, name, timed(phase, getattr(build, name)))
try:
    app(ARGS, prog_name="bipedbench")
except SystemExit as exc:
    if exc.code:
        raise
spent["total"] = time.perf_counter() - started
spent["rest"] = spent["total"] - sum(v for k, v in spent.items() if k != "total")
print(json.dumps(spent))
"""


def _run(command: list[str], code: Path | None) -> tuple[float, str]:
    """(wall seconds, stdout) of ``command`` run from ``code`` (its package first on the path)."""
    env = dict(os.environ)
    if code is not None:
        env["PYTHONPATH"] = str(code)
    started = time.perf_counter()
    done = subprocess.run(command, cwd=code or ROOT, env=env, capture_output=True, text=True)
    wall = time.perf_counter() - started
    if done.returncode:
        raise SystemExit(f"{' '.join(command[:3])}… failed:\n{done.stderr[-2000:]}")
    return wall, done.stdout


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--submissions", type=Path, default=ROOT / "leaderboard" / "submissions")
    parser.add_argument("--out", type=Path, required=True, help="a warm build's output")
    parser.add_argument("--episodes", type=int, default=100)
    parser.add_argument("--code", type=Path, help="time this checkout of bipedbench instead")
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    python, cli = sys.executable, str(Path(sys.executable).with_name("bipedbench"))
    code = args.code.resolve() if args.code else None
    probe = f"import sys, bipedbench.cli; print(' '.join(m for m in {HEAVY!r} if m in sys.modules))"
    heavy = _run([python, "-c", probe], code)[1].split()
    build_args = ["leaderboard", "build", "--submissions", str(args.submissions.resolve()),
                  "--out", str(args.out.resolve()), "--episodes", str(args.episodes)]  # fmt: skip
    driver = _BUILD.replace("PHASES", repr(PHASES)).replace("ARGS", repr(build_args))
    helps, imports, builds = [], [], []
    for _ in range(args.repeat):
        helps.append(_run([cli, "--help"], code)[0])
        imports.append(_run([python, "-c", "import bipedbench.cli"], code)[0])
        wall, out = _run([python, "-c", driver], code)
        builds.append({"wall": wall, **json.loads(out.splitlines()[-1])})
    print(f"code: {code or ROOT}; {args.repeat} runs each, median seconds")
    print(f"bipedbench --help: {statistics.median(helps):.2f} s (runs: "
          f"{', '.join(f'{x:.2f}' for x in helps)})")  # fmt: skip
    print(f"python -c 'import bipedbench.cli': {statistics.median(imports):.2f} s; it imports: "
          f"{', '.join(heavy) or 'none of ' + ', '.join(HEAVY)}")  # fmt: skip
    print("warm build:")
    for phase in ["wall", "total", "import", *PHASES, "rest"]:
        values = [b[phase] for b in builds]
        print(f"  {phase}: {statistics.median(values):.2f} s (runs: "
              f"{', '.join(f'{x:.2f}' for x in values)})")  # fmt: skip


if __name__ == "__main__":
    main()
