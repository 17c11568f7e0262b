"""Batched seeds: N seeds of one run config in one process, their updates stacked.

``bipedbench run --seeds 0-4`` builds one :class:`~bipedbench.training.loop.Trainer` per
seed — its own envs, replay buffer, random streams, networks, optimiser state, evaluation
schedule and run directory (``ROOT/s<seed>``, the layout of a single-seed run) — and one
:class:`~bipedbench.agents.seed_stack.SeedStack` that updates all of them in one batched call.

The protocol stays the paper's for every seed: a seed plays an episode with its frozen
policy, then takes as many updates as the episode had steps, one per batched iteration,
beside the other seeds' pending updates; when they are done it closes the episode
(train.csv row, evaluation, checkpoint) and plays the next (env steps are cheap). A seed
with nothing pending in an iteration is masked: its parameters, optimiser state and random
streams do not move. Each seed samples its minibatches from its own buffer with its own
generator, in the chunks of a single-seed run, and draws its smoothing noise from its own
torch generator, so seed k here is the experiment of ``bipedbench run --seed k`` up to
float rounding (tests/training/test_batched.py).

Masked slots are the waste: ``1 − seed-updates / (N × iterations)``, logged every 1,000
iterations in ``ROOT/batched.csv``. Seeds wait only to align their delayed actor updates
(fewer than ``policy_delay`` iterations per episode) and, at the end, for the slowest seed.
"""

from __future__ import annotations

import copy
import dataclasses
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import nn

from bipedbench.agents.common import Batch, policy_batch
from bipedbench.agents.seed_stack import SeedStack
from bipedbench.training.checkpoint import CsvLog
from bipedbench.training.config import RunConfig
from bipedbench.training.loop import UPDATE_CHUNK, Played, Trainer
from bipedbench.training.progress import progress_bar

ROUND_COLUMNS = ["iterations", "seeds", "updates", "waste", "seconds", "wall_time"]


class SeedAgentView:
    """Seed k's agent as its Trainer sees it: its ``state_dict`` is the single-seed format,
    read back from the stack; it acts and estimates Q with contiguous copies of its
    networks, refreshed after every update, so that acting rounds exactly as in a
    single-seed run (its stacked weights are transposed views, which round differently)."""

    def __init__(self, stack: SeedStack, k: int) -> None:
        self._stack, self._k, self._agent = stack, k, stack.seeds[k]
        self._copy: Any = None
        self._version = -1

    def __getattr__(self, name: str) -> Any:
        return getattr(self._agent, name)

    def state_dict(self) -> dict[str, Any]:
        return self._stack.seed_state_dict(self._k)

    def _current(self) -> Any:
        agent = self._agent
        if self._copy is None:
            self._copy = copy.copy(agent)
            for name, value in vars(agent).items():
                if isinstance(value, nn.Module):
                    module = copy.deepcopy(value)
                    for p in module.parameters():
                        p.data = p.data.contiguous()
                    setattr(self._copy, name, module)
        if self._version != self._stack.version:
            with torch.no_grad():
                for name, value in vars(agent).items():
                    if isinstance(value, nn.Module):
                        mine = getattr(self._copy, name).parameters()
                        for p_copy, p in zip(mine, value.parameters(), strict=True):
                            p_copy.copy_(p)
            self._version = self._stack.version
        return self._copy

    def act(self, obs_window: np.ndarray) -> np.ndarray:
        return self._current().act(obs_window)

    def act_batch(self, obs_windows: np.ndarray) -> np.ndarray:
        return policy_batch(self._current())(obs_windows)

    def q_estimate(self, obs: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        return self._current().q_estimate(obs, action)


def seed_dir(root: Path, seed: int) -> Path:
    return root / f"s{seed}"


def batched_seeds(root: Path) -> list[int] | None:
    """The seeds of the batched run in ``root`` (``root/s<seed>/config.json``), or ``None``
    when ``root`` is a single-seed run directory or holds no seed directories."""
    if (root / "config.json").exists():
        return None
    seeds = sorted(
        int(d.name[1:])
        for d in root.glob("s*")
        if d.name[1:].isdigit() and (d / "config.json").is_file()
    )
    return seeds or None


class BatchedTrainer:
    """N seeds of ``config`` (its ``train.seed`` is replaced by each of ``seeds``).

    Every invalid input raises here, before anything is written, as for :class:`Trainer`.
    Then :meth:`start` or :meth:`resume` (all seeds under one root) and :meth:`run`.
    """

    def __init__(
        self, config: RunConfig, seeds: Sequence[int], threads: int | str | None = None
    ) -> None:
        if not seeds:
            raise ValueError("--seeds: no seeds given")
        self.seeds = list(seeds)
        self.trainers: list[Trainer] = []
        self._rng_states: list[torch.Tensor] = []
        try:
            for seed in self.seeds:
                train = dataclasses.replace(config.train, seed=seed)
                trainer = Trainer(dataclasses.replace(config, train=train), threads)
                trainer.log_prefix = f"seed {seed}: "
                self.trainers.append(trainer)
                # what this seed's updates would draw from next, alone
                self._rng_states.append(self._generator_state(trainer))
        except BaseException:
            self.close()
            raise
        self.config = self.trainers[0].config
        if not getattr(type(self.trainers[0].agent), "seed_batching", False):
            name = self.config.agent
            self.close()
            raise ValueError(
                f"agent {name} does not support batched seeds (seed_batching); run one seed "
                "per process instead (`bipedbench sweep --seeds ...`)"
            )
        self.device = self.trainers[0].device
        self.tuner = self.trainers[0].tuner
        self.stack: SeedStack | None = None
        self.root: Path | None = None

    @staticmethod
    def _generator_state(trainer: Trainer) -> torch.Tensor:
        if trainer.device.type == "cuda":
            return torch.cuda.get_rng_state(trainer.device)
        return torch.get_rng_state()

    def close(self) -> None:
        for trainer in self.trainers:
            trainer.env.close()
            trainer.eval_env.close()

    # --- run directories --------------------------------------------------------------
    def start(self, root: Path) -> None:
        """Creates ``root/s<seed>`` for every seed (each must not exist or be empty)."""
        for trainer, seed in zip(self.trainers, self.seeds, strict=True):
            trainer.start(seed_dir(root, seed))
        self._open(root)

    def resume(self, root: Path) -> list[int]:
        """Resumes every unfinished seed from its newest checkpoint; returns the seeds that
        had already finished (they are dropped from this process)."""
        finished = []
        keep = []
        for i, (trainer, seed) in enumerate(zip(self.trainers, self.seeds, strict=True)):
            run_dir = seed_dir(root, seed)
            if trainer.finished(run_dir):
                finished.append(seed)
                trainer.env.close()
                trainer.eval_env.close()
                continue
            trainer.resume(run_dir)
            self._rng_states[i] = self._generator_state(trainer)
            keep.append(i)
        self.trainers = [self.trainers[i] for i in keep]
        self._rng_states = [self._rng_states[i] for i in keep]
        self.seeds = [self.seeds[i] for i in keep]
        if self.trainers:
            self._open(root)
        return finished

    def _open(self, root: Path) -> None:
        self.root = root
        self.stack = SeedStack([t.agent for t in self.trainers])
        for k, trainer in enumerate(self.trainers):
            generator = torch.Generator(device=self.device)
            generator.set_state(self._rng_states[k])
            trainer.update_generator = generator
            trainer.agent = SeedAgentView(self.stack, k)
        self.round_log = CsvLog(root / "batched.csv", ROUND_COLUMNS)

    # --- the loop ---------------------------------------------------------------------
    def run(self, progress: bool = True) -> None:
        """Trains every seed until ``train.steps``.

        A seed with no updates pending plays its next episode (its policy is then exactly
        the one its single-seed run would play), and that episode's updates join the
        batched iterations, one per iteration, until they are done; then its episode is
        closed (train.csv row, evaluation, checkpoint) and it plays the next one. Seeds
        thus wait for one another only to align their delayed actor updates
        (:meth:`SeedStack.wait`, < ``policy_delay`` iterations per episode).
        """
        if self.stack is None or self.root is None:
            raise RuntimeError("call start(root) or resume(root) before run()")
        progress = progress and sys.stdout.isatty()
        t0 = time.perf_counter() - max(t.state.elapsed for t in self.trainers)
        steps = self.config.train.steps
        for trainer in self.trainers:
            # wall time: of this process, which trains every seed; no bar of its own
            trainer.begin(t0=t0, log_lines=not progress)
        n = len(self.trainers)
        work: list[_Work | None] = [None] * n
        self._window = _Window(n)
        total, done = steps * n, sum(t.state.step for t in self.trainers)
        start = self.config.train.start_steps * n  # all seeds' random steps
        with progress_bar(progress, total, done, start) as bar:
            while True:
                for k in range(n):
                    if work[k] is None:
                        work[k] = self._next_work(k)
                live = [w is not None for w in work]
                if not any(live):
                    break
                on = [w is not None and w.wait == 0 for w in work]
                for w in work:
                    if w is not None and w.wait:
                        w.wait -= 1
                if any(on):
                    self._iterate(work, on)
                    for k, w in enumerate(work):
                        if w is not None and w.next == w.count:
                            self._close(k, w)
                            work[k] = None
                    self._window.add(sum(on), self.round_log, self.trainers[0])
                else:
                    self.stack.skip()
                if self._window.iterations % 200 == 0:
                    last = [t.state.last_eval for t in self.trainers if t.state.last_eval]
                    mean = float(np.mean(last)) if last else None
                    bar(sum(t.state.step for t in self.trainers), mean)
        self._window.flush(self.round_log, self.trainers[0])
        for trainer in self.trainers:
            trainer.finish()

    def _next_work(self, k: int) -> _Work | None:
        """Plays seed k's episodes until one earns updates; ``None`` once its budget is spent."""
        trainer = self.trainers[k]
        steps = self.config.train.steps
        while trainer.state.step < steps:
            played = trainer.play_episode()
            if not played.done:
                return None  # the budget ran out inside the episode: no updates (as alone)
            count = trainer.updates_earned(played)
            if count == 0:
                trainer.close_episode(played, 0, {})
                continue
            return self._prepare(k, played, count)
        return None

    def _prepare(self, k: int, played: Played, count: int) -> _Work:
        """Seed k's minibatches and smoothing noise for ``count`` updates, drawn as its
        single-seed run draws them (ids in chunks of ``UPDATE_CHUNK`` from its generator;
        noise one update at a time from its torch generator)."""
        trainer, device = self.trainers[k], self.device
        batch_size = self.config.train.batch_size
        ids = np.concatenate(
            [
                trainer.buffer.sample_ids(
                    min(UPDATE_CHUNK, count - first) * batch_size, trainer.rng
                )
                for first in range(0, count, UPDATE_CHUNK)
            ]
        )
        arrays = trainer.buffer.gather(ids)
        data = {
            key: torch.from_numpy(np.ascontiguousarray(value, np.float32))
            .to(device, non_blocking=True)
            .view(count, batch_size, *value.shape[1:])
            for key, value in arrays.items()
        }
        generator = trainer.update_generator
        data["smoothing_noise"] = torch.stack(
            [
                torch.randn(batch_size, trainer.act_dim, generator=generator, device=device)
                for _ in range(count)
            ]
        )
        assert self.stack is not None
        return _Work(played, count, data, wait=self.stack.wait(k))

    def _iterate(self, work: list[_Work | None], on: list[bool]) -> None:
        """One batched update: row ``next`` of each active seed's data, zeros elsewhere."""
        stack = self.stack
        assert stack is not None
        ref = next(w for w, a in zip(work, on, strict=True) if a).data  # type: ignore[union-attr]
        fields = {}
        for key, like in ref.items():
            zero = torch.zeros_like(like[0])
            fields[key] = torch.stack(
                [w.data[key][w.next] if a else zero for w, a in zip(work, on, strict=True)]
            )

        def update(_: int) -> None:
            metrics = stack.step(on, Batch(**fields))
            for w, a in zip(work, on, strict=True):
                if a:
                    w.next += 1
                    w.seen.update(metrics)

        if self.tuner is not None:
            self.tuner.run(1, update)
        else:
            update(0)

    def _close(self, k: int, work: _Work) -> None:
        self.trainers[k].close_episode(work.played, work.count, work.metrics(k))


@dataclass
class _Work:
    """A seed's ended episode and its pending updates."""

    played: Played
    count: int
    data: dict[str, torch.Tensor]
    """Minibatch fields and smoothing noise, ``(count, B, …)``."""
    wait: int = 0
    next: int = 0
    seen: _Metrics = field(default_factory=lambda: _Metrics())

    def metrics(self, k: int) -> dict[str, float]:
        return self.seen.means(k)


class _Metrics:
    """Sums of a seed's per-update metrics (tensors: no host sync until its episode ends)."""

    def __init__(self) -> None:
        self.sums: dict[str, torch.Tensor] = {}
        self.counts: dict[str, int] = {}

    def update(self, metrics: dict[str, torch.Tensor]) -> None:
        for key, value in metrics.items():
            self.sums[key] = self.sums[key] + value if key in self.sums else value
            self.counts[key] = self.counts.get(key, 0) + 1

    def means(self, k: int) -> dict[str, float]:
        return {key: float(self.sums[key][k].item()) / self.counts[key] for key in self.sums}


class _Window:
    """batched.csv: a row per 1,000 batched iterations — seed-updates done, the slots the
    masked seeds wasted."""

    EVERY = 1000

    def __init__(self, n: int) -> None:
        self.n, self.iterations, self.updates, self.rows = n, 0, 0, 0
        self.t0 = time.perf_counter()

    def add(self, active: int, log: CsvLog, trainer: Trainer) -> None:
        self.iterations += 1
        self.updates += active
        if self.iterations % self.EVERY == 0:
            self.flush(log, trainer)

    def flush(self, log: CsvLog, trainer: Trainer) -> None:
        window = self.iterations - self.rows * self.EVERY
        if window <= 0:
            return
        log.append(
            {
                "iterations": self.iterations,
                "seeds": self.n,
                "updates": self.updates,
                "waste": 1.0 - self.updates / (self.n * window),
                "seconds": time.perf_counter() - self.t0,
                "wall_time": trainer.wall_time(),
            }
        )
        self.rows += 1
        self.updates, self.t0 = 0, time.perf_counter()


__all__ = ["BatchedTrainer", "batched_seeds", "seed_dir"]
