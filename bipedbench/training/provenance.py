"""Where a run came from: package versions, the git commit of the source tree and the CPU,
recorded in every run's ``config.json``."""

from __future__ import annotations

import contextlib
import importlib.metadata
import os
import platform
import subprocess
from pathlib import Path
from typing import Any


def environment_info() -> dict[str, Any]:
    """Package versions and the git commit of the source tree (if it is a git checkout)."""
    versions = {"python": platform.python_version()}
    for dist in ("bipedbench", "torch", "numpy", "gymnasium", "mujoco", "pybullet"):
        with contextlib.suppress(importlib.metadata.PackageNotFoundError):
            versions[dist] = importlib.metadata.version(dist)
    commit: str | None = None
    with contextlib.suppress(OSError, subprocess.SubprocessError):
        here = Path(__file__).resolve().parent
        out = subprocess.run(
            ["git", "-C", str(here), "rev-parse", "HEAD"], capture_output=True, text=True, timeout=5
        )
        if out.returncode == 0:
            commit = out.stdout.strip()
            dirty = subprocess.run(
                ["git", "-C", str(here), "status", "--porcelain", "--untracked-files=no"],
                capture_output=True,
                text=True,
                timeout=5,
            )
            if dirty.stdout.strip():
                commit += "-dirty"
    return {"versions": versions, "git_commit": commit, "cpu": cpu_fingerprint()}


#: The instruction-set extensions that change which float32 kernels torch and the simulators
#: run: CPUs alike in these (and in family, model, stepping) round alike.
ISA_FLAGS = ("sse4_2", "avx", "avx2", "fma", "avx512f", "avx512bw", "avx512_vnni",
             "avx512_bf16", "amx_tile", "amx_bf16")  # fmt: skip


def cpu_fingerprint() -> str:
    """The CPU's name, family/model/stepping, ISA extensions and count (a virtual machine's
    name alone, e.g. "AMD EPYC", is the same on CPUs that round differently and differ 3× in
    speed)."""
    fields: dict[str, str] = {}
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                key, _, value = line.partition(":")
                fields.setdefault(key.strip(), value.strip())
    except OSError:
        return f"{platform.processor() or platform.machine()}, {os.cpu_count()} CPUs"
    flags = set(fields.get("flags", "").split())
    isa = " ".join(f for f in ISA_FLAGS if f in flags)
    name, family = fields.get("model name", "?"), fields.get("cpu family", "?")
    model, stepping = fields.get("model", "?"), fields.get("stepping", "?")
    return f"{name} | family {family} model {model} stepping {stepping} | {isa}"


def cpu_line() -> str:
    """:func:`cpu_fingerprint` with the CPU count, for a results file."""
    return f"{cpu_fingerprint()} | {os.cpu_count()} CPUs"
