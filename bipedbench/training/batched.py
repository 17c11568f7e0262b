"""Batched seeds: N seeds of one run config in one process, their updates stacked.

``bipedbench run --seeds 0-4`` builds one :class:`~bipedbench.training.loop.Trainer` per
seed — its own envs, replay buffer, random streams, networks, optimiser state, evaluation
schedule and run directory (``ROOT/s<seed>``, the layout of a single-seed run) — and one
:class:`~bipedbench.agents.seed_stack.SeedStack` that updates all of them in one batched call.

The protocol stays the paper's for every seed: in a *round* each seed plays one episode with
its frozen policy (env steps are cheap), then the stack runs as many batched updates as the
longest pending count; a seed with fewer pending updates is masked (its parameters,
optimiser state and random streams do not move) once its own count is done. Each seed
samples its minibatches from its own buffer with its own generator, in the same chunks as a
single-seed run, and draws its smoothing noise from its own torch generator, so seed k here
is the experiment of ``bipedbench run --seed k`` up to float rounding (tests/test_batched.py).

Masking wastes the updates of masked seeds: ``waste = 1 − Σ_k c_k / (N × iterations)`` per
round, logged in ``ROOT/batched.csv``.
"""

from __future__ import annotations

import dataclasses
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import torch

from bipedbench.agents.common import Batch
from bipedbench.agents.seed_stack import SeedStack, masked_rounds
from bipedbench.training.checkpoint import CsvLog
from bipedbench.training.config import RunConfig
from bipedbench.training.loop import UPDATE_CHUNK, Trainer, _progress_bar

#: Batched iterations whose data are gathered and moved to the device at once.
BLOCK = 100
ROUND_COLUMNS = ["round", "seeds", "updates", "iterations", "waste", "seconds", "wall_time"]


class SeedAgentView:
    """Seed k's agent as its Trainer sees it: acts with its own (stacked) weights; its
    ``state_dict`` is the single-seed format, read back from the stack."""

    def __init__(self, stack: SeedStack, k: int) -> None:
        self._stack, self._k, self._agent = stack, k, stack.seeds[k]

    def __getattr__(self, name: str) -> Any:
        return getattr(self._agent, name)

    def state_dict(self) -> dict[str, Any]:
        return self._stack.seed_state_dict(self._k)


def parse_seeds(text: str) -> list[int]:
    """``0-4`` → [0, 1, 2, 3, 4]; ``0,3,7`` → [0, 3, 7]; each ≥ 0, no repeats."""
    seeds: list[int] = []
    try:
        for part in text.split(","):
            part = part.strip()
            if "-" in part:
                lo, hi = (int(x) for x in part.split("-", 1))
                if hi < lo:
                    raise ValueError
                seeds.extend(range(lo, hi + 1))
            else:
                seeds.append(int(part))
    except ValueError:
        raise ValueError(f"--seeds: expected e.g. 0-4 or 0,3,7, got {text!r}") from None
    if any(s < 0 for s in seeds):
        raise ValueError(f"--seeds: seeds must be ≥ 0, got {text!r}")
    if len(set(seeds)) != len(seeds):
        raise ValueError(f"--seeds: a seed repeats in {text!r}")
    return seeds


def seed_dir(root: Path, seed: int) -> Path:
    return root / f"s{seed}"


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
        """Trains every seed until ``train.steps``."""
        if self.stack is None or self.root is None:
            raise RuntimeError("call start(root) or resume(root) before run()")
        progress = progress and sys.stdout.isatty()
        t0 = time.perf_counter() - max(t.state.elapsed for t in self.trainers)
        steps = self.config.train.steps
        for trainer in self.trainers:
            trainer._t0 = t0  # wall time: of this process, which trains every seed
            trainer._log_lines = not progress
            trainer._bar = lambda step, last_eval: None
        total, done = steps * len(self.trainers), sum(t.state.step for t in self.trainers)
        rounds = len(self.round_log.rows())
        with _progress_bar(progress, total, done) as bar:
            while live := [k for k, t in enumerate(self.trainers) if t.state.step < steps]:
                played = {k: self.trainers[k]._play() for k in live}
                counts = [0] * len(self.trainers)
                for k, p in played.items():
                    counts[k] = self.trainers[k]._pending_updates(p) if p.done else 0
                t_round = time.perf_counter()
                metrics, iterations = self._train(counts)
                for k, p in played.items():
                    if p.done:
                        self.trainers[k]._close(p, counts[k], metrics[k])
                rounds += 1
                if iterations:
                    self._log_round(rounds, counts, iterations, time.perf_counter() - t_round)
                last = [t.state.last_eval for t in self.trainers if t.state.last_eval is not None]
                bar(
                    sum(t.state.step for t in self.trainers), float(np.mean(last)) if last else None
                )
        for trainer in self.trainers:
            trainer._finish()

    def _log_round(self, rnd: int, counts: list[int], iterations: int, seconds: float) -> None:
        n = len(self.trainers)
        self.round_log.append(
            {
                "round": rnd,
                "seeds": n,
                "updates": sum(counts),
                "iterations": iterations,
                "waste": 1.0 - sum(counts) / (n * iterations),
                "seconds": seconds,
                "wall_time": self.trainers[0]._wall_time(),
            }
        )

    def _train(self, counts: list[int]) -> tuple[list[dict[str, float]], int]:
        """``counts[k]`` updates of seed k, batched; per-seed mean metrics (one sync)."""
        stack = self.stack
        assert stack is not None
        n = len(self.trainers)
        offsets = stack.offsets()
        iterations = masked_rounds(counts, offsets)
        if iterations == 0:
            return [{} for _ in range(n)], 0
        batch_size = self.config.train.batch_size
        # Each seed's minibatch ids, drawn exactly as its single-seed run draws them.
        ids: list[np.ndarray | None] = []
        for trainer, c in zip(self.trainers, counts, strict=True):
            chunks = [
                trainer.buffer.sample_ids(min(UPDATE_CHUNK, c - first) * batch_size, trainer.rng)
                for first in range(0, c, UPDATE_CHUNK)
            ]
            ids.append(np.concatenate(chunks).reshape(c, batch_size) if c else None)
        sums: dict[str, torch.Tensor] = {}
        seen: dict[str, torch.Tensor] = {}
        stack.begin_round()
        for first in range(0, iterations, BLOCK):
            m = min(BLOCK, iterations - first)
            block, mask = self._block(ids, offsets, counts, first, m)

            def update(j: int, block: dict[str, torch.Tensor] = block, mask=mask) -> None:
                stack.set_active(mask[j])
                out = stack.agent.update(Batch(**{k: v[j] for k, v in block.items()}))
                for key, value in out.items():
                    weighted = value * mask[j]
                    sums[key] = sums[key] + weighted if key in sums else weighted
                    seen[key] = seen[key] + mask[j] if key in seen else mask[j].clone()

            if self.tuner is not None:
                self.tuner.run(m, update)
            else:
                for j in range(m):
                    update(j)
        stack.end_round(counts)
        means = {key: (sums[key] / seen[key].clamp(min=1)).tolist() for key in sums}
        present = {key: seen[key].tolist() for key in seen}
        metrics = [{key: means[key][k] for key in means if present[key][k] > 0} for k in range(n)]
        return metrics, iterations

    def _block(
        self,
        ids: list[np.ndarray | None],
        offsets: list[int],
        counts: list[int],
        first: int,
        m: int,
    ) -> tuple[dict[str, torch.Tensor], torch.Tensor]:
        """Iterations ``first … first + m − 1`` of the round: every field ``(m, N, B, …)``
        (zeros where a seed sits out) on the device, the mask ``(m, N)`` and each active
        seed's smoothing noise, drawn from its own generator one update at a time."""
        n, device = len(self.trainers), self.device
        batch_size = self.config.train.batch_size
        act_dim = self.trainers[0].act_dim
        arrays: dict[str, np.ndarray] = {}
        mask = np.zeros((m, n), np.float32)
        noise = torch.zeros(m, n, batch_size, act_dim, device=device)
        for k, trainer in enumerate(self.trainers):
            if ids[k] is None:
                continue
            lo = max(first, offsets[k])
            hi = min(first + m, offsets[k] + counts[k])
            if hi <= lo:
                continue
            local = ids[k][lo - offsets[k] : hi - offsets[k]]
            gathered = trainer.buffer.gather(local.reshape(-1))
            for key, value in gathered.items():
                if key not in arrays:
                    arrays[key] = np.zeros((m, n, batch_size, *value.shape[1:]), np.float32)
                arrays[key][lo - first : hi - first, k] = value.reshape(
                    hi - lo, batch_size, *value.shape[1:]
                )
            mask[lo - first : hi - first, k] = 1.0
            generator = trainer.update_generator
            for j in range(lo - first, hi - first):
                noise[j, k] = torch.randn(batch_size, act_dim, generator=generator, device=device)
        block = {
            key: torch.from_numpy(value).to(device, non_blocking=True)
            for key, value in arrays.items()
        }
        block["smoothing_noise"] = noise
        return block, torch.from_numpy(mask).to(device)


__all__ = ["BatchedTrainer", "parse_seeds", "seed_dir"]
