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

import contextlib
import json
import os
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

#: The simulator ``reproduce paper`` runs each robot's table on. Walker2d: PyBullet, the
#: paper's own (Roboschool's walker). Atlas (the paper's was Webots, which bipedbench does not
#: have): MuJoCo — its Atlas env steps 2.4× faster than PyBullet's (8.7k against 3.6k steps/s,
#: RESULTS "Atlas stability"), has no 100 rad/s joint-speed cap, and in the learnability pilot
#: (TD3 + r^d, same seed and budget) it learned faster (RESULTS, "Atlas pilot").
DEFAULT_BACKEND = {"walker2d": "pybullet", "atlas": "mujoco"}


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


@dataclass(frozen=True)
class Job:
    """Runs that one process advances: one spec, or seeds of one configuration batched
    (``bipedbench run --seeds``; their directories ``ROOT/<config>/s<seed>`` are the layout
    of a batched run)."""

    specs: tuple[RunSpec, ...]
    state: State

    @property
    def name(self) -> str:
        first = self.specs[0]
        if len(self.specs) == 1:
            return str(first.run_dir)
        return f"{first.run_dir.parent}/s{{{','.join(str(s.seed) for s in self.specs)}}}"

    @property
    def log(self) -> Path:
        first = self.specs[0]
        if len(self.specs) == 1:
            return first.log
        return first.run_dir.parent / f"seeds-{'-'.join(str(s.seed) for s in self.specs)}.log"


def command(spec: RunSpec, state: State) -> list[str]:
    """The ``bipedbench run`` command line that advances ``spec`` from ``state``."""
    return job_command(Job((spec,), state))


def job_command(job: Job) -> list[str]:
    """The ``bipedbench run`` command line that advances every run of ``job``."""
    base = [sys.executable, "-m", "bipedbench.cli", "run"]
    common = ["--threads", "1", "--no-progress"]
    first = job.specs[0]
    if len(job.specs) == 1:
        if job.state == "resume":
            return [*base, "--resume", str(first.run_dir), "--steps", str(first.steps), *common]
        return [*base, *first.args, "--out", str(first.run_dir), *common]
    seeds = ",".join(str(s.seed) for s in job.specs)
    root = str(first.run_dir.parent)
    if job.state == "resume":
        return [*base, "--resume", root, "--seeds", seeds, "--steps", str(first.steps), *common]
    args = list(first.args)
    i = args.index("--seed")
    del args[i : i + 2]
    return [*base, *args, "--seeds", seeds, "--out", root, *common]


def plan(specs: list[RunSpec], jobs: int, batch_seeds: bool, echo=print) -> list[Job]:
    """The jobs that advance every unfinished spec. With ``batch_seeds`` the seeds of one
    configuration in the same state share a process, split into at most ``jobs`` balanced
    groups (one process per core)."""
    pending: list[tuple[RunSpec, State]] = []
    for spec in specs:
        state = run_state(spec)
        if state == "finished":
            echo(f"finished: {spec.run_dir}")
            continue
        if state == "new" and spec.run_dir.exists():
            # Killed before its first checkpoint: nothing to resume from.
            shutil.rmtree(spec.run_dir)
        pending.append((spec, state))
    if not batch_seeds:
        return [Job((spec,), state) for spec, state in pending]
    groups: dict[tuple, list[RunSpec]] = {}
    for spec, state in pending:
        args = list(spec.args)
        if "--seed" in args:
            i = args.index("--seed")
            del args[i : i + 2]
        groups.setdefault((spec.run_dir.parent, tuple(args), spec.steps, state), []).append(spec)
    out = []
    for (_, _, _, state), members in groups.items():
        parts = min(len(members), max(1, jobs))
        for i in range(parts):
            chunk = members[i::parts]
            out.append(Job(tuple(chunk), state))
    return out


def execute(
    specs: list[RunSpec], jobs: int, echo=print, batch_seeds: bool = False
) -> dict[Path, int]:
    """Runs every unfinished spec, ``jobs`` processes at a time; returns each started run's
    exit code (a batched process's for each of its seeds)."""
    if jobs < 1:
        raise ValueError(f"jobs must be ≥ 1, got {jobs}")
    pending = plan(specs, jobs, batch_seeds, echo)
    running: list[tuple[Job, subprocess.Popen, object]] = []
    codes: dict[Path, int] = {}
    while pending or running:
        while pending and len(running) < jobs:
            job = pending.pop(0)
            job.specs[0].run_dir.parent.mkdir(parents=True, exist_ok=True)
            cmd = job_command(job)
            log = job.log.open("a")
            log.write(f"\n$ {shlex.join(cmd)}\n")
            log.flush()
            echo(f"{'resuming' if job.state == 'resume' else 'starting'}: {job.name}")
            running.append((job, subprocess.Popen(cmd, stdout=log, stderr=log), log))
        time.sleep(0.2)
        for item in list(running):
            job, proc, log = item
            if proc.poll() is not None:
                log.close()
                for spec in job.specs:
                    codes[spec.run_dir] = proc.returncode
                running.remove(item)
                echo(
                    f"{'done' if proc.returncode == 0 else 'failed'}: {job.name} "
                    f"(exit {proc.returncode}; log {job.log})"
                )
    return codes


def _die_with_parent() -> None:  # pragma: no cover - runs in the child before exec
    """The run dies with the Ray worker that started it (Linux), so that a retried task
    never races an orphan of the killed one on the same run directory."""
    import ctypes
    import signal

    with contextlib.suppress(OSError, AttributeError):
        ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG


def run_job(job: Job, batch_seeds: bool) -> int:
    """Advances ``job`` from whatever state its directories are in now (a Ray task: a retry
    after a lost worker resumes from the last checkpoint); returns the exit code."""
    job.log.parent.mkdir(parents=True, exist_ok=True)
    job.log.with_suffix(".pid").write_text(str(os.getpid()))
    code = 0
    with job.log.open("a") as log:
        for part in plan(list(job.specs), 1, batch_seeds, echo=lambda _: None):
            cmd = job_command(part)
            log.write(f"\n$ {shlex.join(cmd)}\n")
            log.flush()
            done = subprocess.run(cmd, stdout=log, stderr=log, preexec_fn=_die_with_parent)
            code = code or done.returncode
    return code


def execute_ray(
    specs: list[RunSpec],
    echo=print,
    batch_seeds: bool = False,
    address: str | None = None,
    num_cpus: float = 1,
    num_gpus: float = 0,
    local_cpus: int | None = None,
    retries: int = 3,
) -> dict[Path, int]:
    """Runs every unfinished spec as Ray tasks (one per job, ``num_cpus``/``num_gpus``
    each, retried up to ``retries`` times when a worker dies); the run directories must be
    on a filesystem every node sees. ``address``: an existing cluster (``ray start
    --head`` on one machine, ``ray start --address HEAD:6379`` on the others), or ``None``
    for a local one with ``local_cpus`` CPUs."""
    try:
        import ray
    except ImportError:
        raise ValueError("--executor ray needs Ray: pip install 'bipedbench[ray]'") from None
    jobs = plan(specs, max(1, int(local_cpus or 1)), batch_seeds, echo)
    if not jobs:
        return {}
    if not ray.is_initialized():
        if address:
            ray.init(address=address, log_to_driver=False)
        else:
            ray.init(num_cpus=local_cpus, log_to_driver=False, include_dashboard=False)
    task = ray.remote(num_cpus=num_cpus, num_gpus=num_gpus, max_retries=retries)(run_job)
    refs = {}
    for job in jobs:
        echo(f"{'resuming' if job.state == 'resume' else 'starting'} (ray): {job.name}")
        refs[task.remote(job, batch_seeds)] = job
    codes: dict[Path, int] = {}
    remaining = list(refs)
    while remaining:
        ready, remaining = ray.wait(remaining, num_returns=1)
        job = refs[ready[0]]
        try:
            code = ray.get(ready[0])
        except ray.exceptions.RayError as exc:  # retries exhausted
            echo(f"failed: {job.name} ({type(exc).__name__})")
            code = -1
        for spec in job.specs:
            codes[spec.run_dir] = code
        echo(f"{'done' if code == 0 else 'failed'}: {job.name} (exit {code}; log {job.log})")
    return codes
