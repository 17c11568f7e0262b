"""Starting and resuming runs: what ``bipedbench run`` does, callable from Python.

:func:`new_run` takes a :class:`RunConfig` (however it was made: flags, a JSON file, a run
set), names the run directory and creates it; :func:`resume_run` applies the resume rules
(which settings a resumed run may change) and restores the last checkpoint. Both return a
:class:`Launch`, whose trainer :meth:`~Launch.run` trains to the end.
"""

from __future__ import annotations

import time
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path

from bipedbench.training.batched import BatchedTrainer, batched_seeds, seed_dir
from bipedbench.training.config import ConfigError, EnvConfig, RunConfig
from bipedbench.training.loop import Trainer
from bipedbench.training.runs import read_run_config

#: What a resumed run may be given besides its directory: execution settings and the step
#: budget. Everything else is the saved config.json's.
RESUME_SETTINGS = ("steps", "device", "threads", "q_error_envs", "progress", "seeds")


def check_resume_settings(given: Iterable[str]) -> None:
    """Raises :class:`ConfigError` naming the settings (``--flag`` spelling) a resumed run
    cannot take; ``given`` are option names (``eval_every``) or raw arguments."""
    refused = [g if g.startswith("-") else "--" + g.replace("_", "-") for g in given
               if g not in RESUME_SETTINGS]  # fmt: skip
    if refused:
        raise ConfigError(
            "--resume continues a run with its saved config.json; only --steps, --device, "
            "--threads, --q-error-envs, --[no-]progress (and --seeds, for a batched run) "
            f"may be given, not {', '.join(refused)}"
        )


def default_run_dir(agent: str, env: EnvConfig, seed: int | None) -> Path:
    """``runs/AGENT-ENV-sSEED-TIME`` (``-seeds-TIME`` for a batched run, ``seed=None``)."""
    stamp = time.strftime("%Y%m%d-%H%M%S")
    label = "seeds" if seed is None else f"s{seed}"
    return Path("runs") / f"{agent}-{env.tag()}-{label}-{stamp}"


@dataclass
class Launch:
    """A run ready to train: its trainer (one seed, or several batched) and what to say."""

    trainer: Trainer | BatchedTrainer | None
    """``None`` when there is nothing left to train (a finished run)."""
    run_dir: Path
    """The run directory (a batched run's root)."""
    messages: list[str] = field(default_factory=list)
    """Lines for the user: the directory, what is resumed, warnings."""
    warnings: list[str] = field(default_factory=list)

    @property
    def batched(self) -> bool:
        return isinstance(self.trainer, BatchedTrainer)

    def run(self, progress: bool = True) -> None:
        if self.trainer is not None:
            self.trainer.run(progress=progress)


def new_run(
    config: RunConfig,
    out: Path | None = None,
    threads: int | str | None = "auto",
    seeds: list[int] | None = None,
) -> Launch:
    """Builds the trainer of ``config`` (every invalid input raises here, before anything is
    written) and creates its run directory ``out`` (default :func:`default_run_dir`); with
    ``seeds``, the seeds batched in one process, ``out/s<seed>`` each."""
    if seeds is not None:
        root = out or default_run_dir(config.agent, config.env, None)
        batched = BatchedTrainer(config, seeds, threads)
        batched.start(root)
        message = (
            f"Run directories: {root}/s{{{','.join(map(str, seeds))}}} (one per seed; "
            f"{root}/batched.csv logs each round of batched updates)"
        )
        return Launch(batched, root, [message])
    trainer = Trainer(config, threads)
    resolved = trainer.config.train
    warnings = []
    if resolved.steps <= resolved.start_steps:
        warnings.append(
            f"warning: --steps {resolved.steps} ≤ --start-steps {resolved.start_steps}: "
            "random actions only, the agent is never updated"
        )
    run_dir = out or default_run_dir(config.agent, config.env, config.train.seed)
    trainer.start(run_dir)
    message = f"Run directory: {run_dir} (config.json, evaluations.csv, train.csv)"
    return Launch(trainer, run_dir, [message], warnings)


def resume_run(
    run_dir: Path,
    threads: int | str | None = "auto",
    steps: int | None = None,
    device: str | None = None,
    q_error_envs: int | None = None,
    seeds: list[int] | None = None,
) -> Launch:
    """Continues ``run_dir`` (a run, or a batched run's root) from its last checkpoint with
    its saved config; only the budget and execution settings may change. ``seeds``: some
    seeds of a batched run."""
    batched_root = batched_seeds(run_dir)
    if seeds is not None:
        if batched_root is None:
            raise ConfigError(f"--seeds: {run_dir} is not a batched run (ROOT/s<seed>/)")
        missing = sorted(set(seeds) - set(batched_root))
        if missing:
            raise ConfigError(f"--seeds: {run_dir} has no seed(s) {missing}")
        batched_root = seeds
    config = read_run_config(
        run_dir if batched_root is None else seed_dir(run_dir, batched_root[0])
    )
    if steps is not None:
        config.train.steps = steps
    if device is not None:
        config.device = device
    if q_error_envs is not None:
        config.train.q_error_envs = q_error_envs
    if batched_root is not None:
        batched = BatchedTrainer(config, batched_root, threads)
        messages = []
        finished = batched.resume(run_dir)
        if finished:
            messages.append(f"Finished already: seeds {', '.join(map(str, finished))}.")
        if not batched.trainers:
            return Launch(None, run_dir, messages)
        at = ", ".join(
            f"s{s} at {t.state.step}" for s, t in zip(batched.seeds, batched.trainers, strict=True)
        )
        return Launch(batched, run_dir, [*messages, f"Resuming {run_dir}: {at}."])
    trainer = Trainer(config, threads)
    if trainer.finished(run_dir):
        done = f"{run_dir} has finished its {trainer.config.train.steps} steps."
        return Launch(None, run_dir, [done])
    trainer.resume(run_dir)
    return Launch(trainer, run_dir, [f"Resuming {run_dir} at step {trainer.state.step}."])
