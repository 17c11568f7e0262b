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
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

from bipedbench.experiments import paper
from bipedbench.training.checkpoint import write_json
from bipedbench.training.config import ConfigError, EnvConfig, RunConfig, TrainConfig, from_dict

State = Literal["finished", "resume", "new"]

#: The simulator ``reproduce paper`` runs each robot's table on. Walker2d: PyBullet, the
#: paper's own (Roboschool's walker). Atlas (the paper's was Webots, which bipedbench does not
#: have): PyBullet — on Atlas-v2, the paper's robot, its contact is Webots' (a spring and a
#: damper per contact point, the bounce), and in the v2 pilot (TD3 + r^d, 300k steps, seed 0,
#: benchmarks/results/atlas.md, "Atlas pilot on Atlas-v2") it learned further (best 2423.8,
#: against MuJoCo's 1426.4). (The v0 table ran on MuJoCo, where only v0 learned.)
DEFAULT_BACKEND = {"walker2d": "pybullet", "atlas": "pybullet"}

#: The env version of a robot's table where it is not the robot's latest (``--run-args
#: "--env-version vN"`` overrides it). None now: Atlas' table runs on its latest, v2, the
#: paper's robot, which its pilot showed learning on both simulators (the v0 table of round 4
#: ran ``--run-args "--env-version v0"``).
TABLE_VERSION: dict[str, str] = {}


def table_overrides(robot: str, overrides: Mapping[str, Any] | None) -> dict[str, Any]:
    """The table's run-flag overrides: its :data:`TABLE_VERSION` unless ``overrides`` (the
    user's ``--run-args``) name another ``env.version``."""
    table = {"env.version": TABLE_VERSION[robot]} if robot in TABLE_VERSION else {}
    return {**table, **(overrides or {})}


@dataclass(frozen=True)
class RunSpec:
    """One run of the set: its directory and the config that starts it."""

    method: str
    seed: int
    run_dir: Path
    config: RunConfig

    @property
    def steps(self) -> int:
        assert self.config.train.steps is not None
        return self.config.train.steps

    @property
    def log(self) -> Path:
        return self.run_dir.with_name(f"{self.run_dir.name}.log")


def run_config(
    agent: str,
    reward: str,
    backend: str,
    robot: str,
    seed: int,
    steps: int | None = None,
    q_error: bool = False,
    overrides: Mapping[str, Any] | None = None,
) -> RunConfig:
    """The config of ``bipedbench run --backend B --robot R --agent A --reward W --seed S
    --steps N [--q-error]`` (steps default to the robot's paper budget), with ``overrides``
    (dotted paths, :meth:`RunConfig.with_fields`) on top; the agent's fields are checked."""
    from bipedbench.agents import get_agent
    from bipedbench.training.config import to_jsonable

    cls = get_agent(agent)
    steps = steps or paper.BUDGET.get(robot, paper.BUDGET["walker2d"])
    config = RunConfig(
        agent,
        to_jsonable(cls.config_class()),
        TrainConfig(steps=steps, seed=seed, q_error=q_error),
        EnvConfig(backend, robot, None),
        reward,
    )
    if overrides:
        config = config.with_fields(overrides)
        if config.agent != agent:
            cls = get_agent(config.agent)
    from_dict(cls.config_class, config.agent_config, f"agent {config.agent}")
    if config.train.steps is None:
        raise ConfigError("train.steps: a run of a set needs a step budget")
    return config


def paper_specs(
    root: Path,
    robot: str,
    backend: str,
    seeds: list[int],
    methods: list[str] | None = None,
    steps: int | None = None,
    overrides: Mapping[str, Any] | None = None,
    q_error: bool = False,
) -> list[RunSpec]:
    """The runs of the paper's table; with ``q_error`` also its Q-value-error runs (ATD3 and
    ATD3_RNN on r^d − 0.5), every r^d − 0.5 run measuring ``--q-error``. ``overrides``
    apply to every run (:func:`run_config`). Unknown methods raise ``ValueError``."""
    default = [*paper.METHODS, *(m for m in paper.Q_ERROR_METHODS if m not in paper.METHODS)]
    methods = methods or (default if q_error else list(paper.METHODS))
    unknown = [m for m in methods if m not in paper.ALL_METHODS]
    if unknown:
        known = ", ".join(paper.ALL_METHODS)
        raise ValueError(f"unknown method(s) {unknown}; the paper's are: {known}")
    if not seeds or any(s < 0 for s in seeds):
        raise ValueError(f"seeds must be non-negative integers, got {seeds}")
    out = []
    for name in methods:
        m = paper.ALL_METHODS[name]
        for seed in seeds:
            measure = q_error and m.reward == "paper_rd"
            config = run_config(m.agent, m.reward, backend, robot, seed, steps, measure, overrides)
            out.append(RunSpec(name, seed, root / name / f"s{seed}", config))
    return out


def grid_specs(
    root: Path,
    agents: list[str],
    rewards: list[str],
    backends: list[str],
    robots: list[str],
    seeds: list[int],
    steps: int | None = None,
    overrides: Mapping[str, Any] | None = None,
) -> list[RunSpec]:
    """Every combination as ``ROOT/<agent>-<reward>-<robot>-<backend>/s<seed>`` (``bipedbench
    sweep``); names are checked up front by :func:`check_grid`."""
    check_grid(agents, rewards, backends, robots)
    out = []
    for agent in agents:
        for reward in rewards:
            for robot in robots:
                for backend in backends:
                    name = f"{agent}-{reward.replace('+', '_')}-{robot}-{backend}"
                    for seed in seeds:
                        config = run_config(
                            agent, reward, backend, robot, seed, steps, overrides=overrides
                        )
                        out.append(RunSpec(name, seed, root / name / f"s{seed}", config))
    return out


GRID_AXES = ("agents", "rewards", "backends", "robots")


def load_grid(path: Path) -> tuple[dict[str, list[str]], list[int] | None]:
    """A sweep's TOML ``[grid]`` table: the axes it gives (:data:`GRID_AXES`, as lists of
    names) and its seeds (``None`` if it gives none)."""
    import tomllib

    try:
        table = tomllib.loads(Path(path).read_text()).get("grid")
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as exc:
        raise ConfigError(f"{path}: not a readable TOML grid ({exc})") from None
    if not isinstance(table, dict):
        raise ConfigError(f"{path}: needs a [grid] table")
    unknown = sorted(set(table) - {*GRID_AXES, "seeds"})
    if unknown:
        raise ConfigError(f"{path}: unknown [grid] key(s) {unknown}")
    for key, values in table.items():
        if not isinstance(values, list):
            raise ConfigError(f"{path}: [grid] {key} must be a list, got {values!r}")
    axes = {k: [str(v) for v in table[k]] for k in GRID_AXES if k in table}
    seeds = None
    if "seeds" in table:
        try:
            seeds = [int(v) for v in table["seeds"]]
        except (TypeError, ValueError):
            raise ConfigError(f"{path}: [grid] seeds must be integers") from None
    return axes, seeds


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

    @property
    def config_file(self) -> Path:
        """Where a new job's config is written for ``bipedbench run --config``."""
        return self.log.with_suffix(".run.json")


def job_command(job: Job) -> list[str]:
    """The ``bipedbench run`` command line that advances every run of ``job``; a new job's
    config is written to :attr:`Job.config_file` first."""
    base = [sys.executable, "-m", "bipedbench.cli", "run"]
    common = ["--threads", "1", "--no-progress"]
    first = job.specs[0]
    batched = len(job.specs) > 1
    seeds = ",".join(str(s.seed) for s in job.specs)
    target = str(first.run_dir.parent if batched else first.run_dir)
    if job.state == "resume":
        chosen = ["--seeds", seeds] if batched else []
        return [*base, "--resume", target, *chosen, "--steps", str(first.steps), *common]
    job.config_file.parent.mkdir(parents=True, exist_ok=True)
    write_json(job.config_file, first.config.to_dict())
    chosen = ["--seeds", seeds] if batched else []
    return [*base, "--config", str(job.config_file), *chosen, "--out", target, *common]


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
        unseeded = json.dumps(spec.config.with_fields({"train.seed": 0}).to_dict(), sort_keys=True)
        groups.setdefault((spec.run_dir.parent, unseeded, state), []).append(spec)
    out = []
    for (_, _, state), members in groups.items():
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


@dataclass(frozen=True)
class Execution:
    """How a run set executes (``--executor``, ``--jobs``, ``--batch-seeds``, ``--ray-*``)."""

    executor: str = "local"
    """local: subprocesses on this machine; ray: one Ray task per job."""
    jobs: int = 0
    """Runs (processes) at a time; 0: one per usable core."""
    batch_seeds: str = "auto"
    """on: the seeds of one config share a process; off: a process per seed; auto: on with
    CUDA, off on a CPU (where batched seeds measured no faster, RESULTS)."""
    ray_address: str | None = None
    ray_cpus: float = 1.0
    ray_gpus: float = 0.0

    def validate(self) -> None:
        if self.executor not in ("local", "ray"):
            raise ConfigError(f"--executor takes local or ray, got {self.executor!r}")
        if self.batch_seeds not in ("auto", "on", "off"):
            raise ConfigError(f"--batch-seeds takes auto, on or off, got {self.batch_seeds!r}")
        if self.jobs < 0:
            raise ConfigError(f"--jobs must be ≥ 0, got {self.jobs}")

    def batching(self) -> bool:
        """Whether seeds are batched: ``auto`` decides by the presence of CUDA."""
        if self.batch_seeds == "auto":
            import torch

            return torch.cuda.is_available()
        return self.batch_seeds == "on"


def execute_run_set(
    specs: list[RunSpec], execution: Execution = Execution(), echo: Callable = print
) -> None:
    """Advances every unfinished run of ``specs``; raises :class:`ConfigError` naming the
    runs that failed or did not finish."""
    execution.validate()
    batch = execution.batching()
    jobs = execution.jobs or max(1, len(os.sched_getaffinity(0)))
    if execution.executor == "ray":
        codes = execute_ray(specs, echo, batch, execution.ray_address, execution.ray_cpus,
                            execution.ray_gpus, jobs)  # fmt: skip
    else:
        codes = execute(specs, jobs, echo, batch_seeds=batch)
    failed = [str(d) for d, code in codes.items() if code != 0]
    if failed:
        raise ConfigError(f"{len(failed)} run(s) failed (see their .log): {', '.join(failed)}")
    unfinished = [str(s.run_dir) for s in specs if run_state(s) != "finished"]
    if unfinished:
        raise ConfigError(f"not finished: {', '.join(unfinished)}; run the same command again")


def reproduce_paper(
    root: Path,
    robot: str = "walker2d",
    backend: str | None = None,
    seeds: list[int] | None = None,
    methods: list[str] | None = None,
    steps: int | None = None,
    overrides: Mapping[str, Any] | None = None,
    q_error: bool = False,
    execution: Execution = Execution(),
    similarity_episodes: int = 10,
    echo: Callable = print,
) -> Path:
    """``bipedbench reproduce paper``: the paper's table for ``robot`` (on ``backend``,
    default :data:`DEFAULT_BACKEND`; env version :data:`TABLE_VERSION`), executed resumably,
    then ``ROOT/report`` with the gait similarity of every run; returns report.md's path."""
    from bipedbench.experiments.run_analysis import report_runs

    backend = backend or DEFAULT_BACKEND[robot]
    specs = paper_specs(root, robot, backend, seeds or list(range(5)), methods, steps,
                        table_overrides(robot, overrides), q_error)  # fmt: skip
    execute_run_set(specs, execution, echo)
    return report_runs([s.run_dir for s in specs], root / "report", True, similarity_episodes)


def run_sweep(
    root: Path,
    axes: Mapping[str, list[str]],
    seeds: list[int],
    steps: int | None = None,
    overrides: Mapping[str, Any] | None = None,
    execution: Execution = Execution(),
    echo: Callable = print,
) -> Path:
    """``bipedbench sweep``: every combination of ``axes`` (:data:`GRID_AXES`) × ``seeds``,
    executed resumably, then ``ROOT/report``; returns report.md's path."""
    from bipedbench.experiments.run_analysis import report_runs

    specs = grid_specs(root, *(list(axes[k]) for k in GRID_AXES), seeds, steps, overrides)
    execute_run_set(specs, execution, echo)
    return report_runs([s.run_dir for s in specs], root / "report", False, 1)
