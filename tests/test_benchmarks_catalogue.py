"""The benchmarks catalogue (benchmarks/README.md) lists every benchmark, and each command it
gives starts: run as modules in one subprocess with ``--help`` (no test imports a benchmark)."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CATALOGUE = (ROOT / "benchmarks" / "README.md").read_text()


def test_every_benchmark_is_in_the_catalogue():
    scripts = sorted(
        f"{p.parent.name}/{p.stem}"
        for folder in ("perf", "experiments")
        for p in (ROOT / "benchmarks" / folder).glob("*.py")
        if p.stem != "__init__"
    )
    listed = set(re.findall(r"^\| `(\w+)` \|", CATALOGUE, flags=re.M))
    assert scripts and {s.split("/")[1] for s in scripts} <= listed, sorted(
        {s.split("/")[1] for s in scripts} - listed
    )


def test_the_catalogue_commands_start():
    modules = sorted(set(re.findall(r"python -m (benchmarks\.\w+\.\w+)", CATALOGUE)))
    with_help = [
        m for m in modules if "argparse" in (ROOT / (m.replace(".", "/") + ".py")).read_text()
    ]
    assert len(with_help) >= 12
    code = (
        "import runpy, sys\n"
        f"for m in {with_help!r}:\n"
        "    sys.argv = [m, '--help']\n"
        "    try:\n"
        "        runpy.run_module(m, run_name='__main__')\n"
        "    except SystemExit as e:\n"
        "        assert e.code in (0, None), (m, e.code)\n"
        "    print('@@started', m)\n"
    )
    done = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True,
                          timeout=300)  # fmt: skip
    assert done.returncode == 0, done.stderr[-2000:]
    assert done.stdout.count("@@started ") == len(with_help), done.stdout
