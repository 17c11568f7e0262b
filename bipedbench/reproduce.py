"""``bipedbench reproduce paper`` and ``bipedbench sweep``: resumable sets of runs.

One run directory per (method, seed) under a root, ``ROOT/<method>/s<seed>``, each an
ordinary ``bipedbench run`` directory (so ``eval``, ``rollout``, ``analyze`` and ``report``
work on it). Executing the set is idempotent: a finished run is skipped, a killed one is
resumed from its last checkpoint (``bipedbench run --resume``), one killed before its first
checkpoint starts again, and a missing one starts. Runs execute as subprocesses, ``jobs``
at a time with one torch thread each (the local executor); each appends its output to
``ROOT/<method>/s<seed>.log``. When all have finished, ``ROOT/report/`` gets the report:
the reward table beside the paper's, learning curves, and the gait similarity of every
run's best policy.
"""

from __future__ import annotations

import json
import shlex
import shutil
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

from bipedbench import paper

State = Literal["finished", "resume", "new"]


@dataclass(frozen=True)
class RunSpec:
    """One run of the set: its directory and the ``bipedbench run`` arguments that start it."""

    method: str
    seed: int
    run_dir: Path
    args: tuple[str, ...]
    steps: int

    @property
    def log(self) -> Path:
        return self.run_dir.with_name(f"{self.run_dir.name}.log")


def paper_specs(
    root: Path,
    robot: str,
    backend: str,
    seeds: list[int],
    methods: list[str] | None = None,
    steps: int | None = None,
    run_args: list[str] | None = None,
    q_error: bool = False,
) -> list[RunSpec]:
    """The runs of the paper's table; with ``q_error`` also its Q-value-error runs (ATD3 and
    ATD3_RNN on r^d − 0.5), every r^d − 0.5 run measuring ``--q-error``. Unknown methods
    raise ``ValueError``."""
    default = [*paper.METHODS, *(m for m in paper.Q_ERROR_METHODS if m not in paper.METHODS)]
    methods = methods or (default if q_error else list(paper.METHODS))
    unknown = [m for m in methods if m not in paper.ALL_METHODS]
    if unknown:
        known = ", ".join(paper.ALL_METHODS)
        raise ValueError(f"unknown method(s) {unknown}; the paper's are: {known}")
    if not seeds or any(s < 0 for s in seeds):
        raise ValueError(f"seeds must be non-negative integers, got {seeds}")
    steps = steps or paper.BUDGET.get(robot, paper.BUDGET["walker2d"])
    out = []
    for name in methods:
        m = paper.ALL_METHODS[name]
        for seed in seeds:
            run_dir = root / name / f"s{seed}"
            args = ("--backend", backend, "--robot", robot, "--agent", m.agent)
            args += ("--reward", m.reward, "--seed", str(seed), "--steps", str(steps))
            if q_error and m.reward == "paper_rd":
                args += ("--q-error",)
            out.append(RunSpec(name, seed, run_dir, (*args, *(run_args or ())), steps))
    return out


def grid_specs(
    root: Path,
    agents: list[str],
    rewards: list[str],
    backends: list[str],
    robots: list[str],
    seeds: list[int],
    steps: int | None = None,
    run_args: list[str] | None = None,
) -> list[RunSpec]:
    """Every combination as ``ROOT/<agent>-<reward>-<robot>-<backend>/s<seed>`` (``bipedbench
    sweep``); names are checked by the runs themselves, up front by :func:`check_grid`."""
    out = []
    for agent in agents:
        for reward in rewards:
            for robot in robots:
                for backend in backends:
                    name = f"{agent}-{reward.replace('+', '_')}-{robot}-{backend}"
                    budget = steps or paper.BUDGET.get(robot, paper.BUDGET["walker2d"])
                    for seed in seeds:
                        args = ("--backend", backend, "--robot", robot, "--agent", agent)
                        args += ("--reward", reward, "--seed", str(seed), "--steps", str(budget))
                        run_dir = root / name / f"s{seed}"
                        out.append(RunSpec(name, seed, run_dir, (*args, *(run_args or ())), budget))
    return out


def check_grid(
    agents: list[str], rewards: list[str], backends: list[str], robots: list[str]
) -> None:
    """Unknown agent, reward spec, backend or robot names raise ``ValueError`` before any run."""
    from bipedbench.agents import get_agent
    from bipedbench.backends import BACKENDS
    from bipedbench.rewards.spec import parse_reward_spec
    from bipedbench.robots.registry import ROBOTS

    for agent in agents:
        get_agent(agent)
    for reward in rewards:
        parse_reward_spec(reward)
    for backend in backends:
        BACKENDS.get(backend)
    for robot in robots:
        ROBOTS.get(robot)


def run_state(spec: RunSpec) -> State:
    """Whether ``spec``'s directory holds a finished run, a resumable one or nothing usable."""
    summary = spec.run_dir / "summary.json"
    if summary.is_file() and json.loads(summary.read_text()).get("steps", 0) >= spec.steps:
        return "finished"
    if (spec.run_dir / "checkpoints" / "latest.json").is_file():
        return "resume"
    return "new"


def command(spec: RunSpec, state: State) -> list[str]:
    """The ``bipedbench run`` command line that advances ``spec`` from ``state``."""
    base = [sys.executable, "-m", "bipedbench.cli", "run"]
    common = ["--threads", "1", "--no-progress"]
    if state == "resume":
        return [*base, "--resume", str(spec.run_dir), "--steps", str(spec.steps), *common]
    return [*base, *spec.args, "--out", str(spec.run_dir), *common]


def execute(specs: list[RunSpec], jobs: int, echo=print) -> dict[Path, int]:
    """Runs every unfinished spec, ``jobs`` at a time; returns each started run's exit code."""
    if jobs < 1:
        raise ValueError(f"jobs must be ≥ 1, got {jobs}")
    pending = []
    for spec in specs:
        state = run_state(spec)
        if state == "finished":
            echo(f"finished: {spec.run_dir}")
            continue
        if state == "new" and spec.run_dir.exists():
            # Killed before its first checkpoint: nothing to resume from.
            shutil.rmtree(spec.run_dir)
        pending.append((spec, state))
    running: list[tuple[RunSpec, subprocess.Popen, object]] = []
    codes: dict[Path, int] = {}
    while pending or running:
        while pending and len(running) < jobs:
            spec, state = pending.pop(0)
            spec.run_dir.parent.mkdir(parents=True, exist_ok=True)
            cmd = command(spec, state)
            log = spec.log.open("a")
            log.write(f"\n$ {shlex.join(cmd)}\n")
            log.flush()
            echo(f"{'resuming' if state == 'resume' else 'starting'}: {spec.run_dir}")
            running.append((spec, subprocess.Popen(cmd, stdout=log, stderr=log), log))
        time.sleep(0.2)
        for item in list(running):
            spec, proc, log = item
            if proc.poll() is not None:
                log.close()
                codes[spec.run_dir] = proc.returncode
                running.remove(item)
                echo(
                    f"{'done' if proc.returncode == 0 else 'failed'}: {spec.run_dir} "
                    f"(exit {proc.returncode}; log {spec.log})"
                )
    return codes
