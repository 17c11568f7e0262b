"""Torch's CPU thread count for training: a fixed number, or measured (``--threads auto``).

``torch.set_num_threads(n)`` sets the intra-op pool that splits each matmul and element-wise
kernel over ``n`` threads. For these small networks (batch 100) a second thread on an idle
2-core machine made training 1.06× (TD3) to 1.26× (ATD3_RNN) faster, but when another
process holds one of the cores the same setting is ≈ 30× slower: every kernel waits at
OpenMP's barrier for a thread that is not scheduled (benchmarks/RESULTS.md). A good count
therefore depends on the load at the time, so ``auto`` measures it: :class:`ThreadTuner`
times real training updates at each candidate count and keeps the fastest, again every
``period`` updates and as soon as updates turn several times slower than at the last probe.
The probe updates are ordinary training updates, so probing wastes no work; but the float
rounding of a kernel depends on how it is split, so a run under ``auto`` is not
bit-reproducible (differences ≈ 1e-7 per update). Give a number for bit-exact runs.
"""

from __future__ import annotations

import os
import statistics
import time
from collections.abc import Callable

import torch

from bipedbench.training.config import ConfigError


def usable_cores() -> int:
    """CPUs this process may run on (its affinity mask), at least 1."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):  # not Linux
        return max(1, os.cpu_count() or 1)


def candidate_counts(cores: int, limit: int = 8) -> list[int]:
    """1, 2, 4, … up to ``min(cores, limit)``: wider pools only split these matmuls thinner."""
    counts, n = [], 1
    while n <= min(cores, limit):
        counts.append(n)
        n *= 2
    return counts


def parse_threads(value: str | int | None) -> int | str | None:
    """``None`` (leave torch's setting), a positive count, or ``"auto"``."""
    if value is None or value == "auto":
        return value
    try:
        n = int(value)
    except (TypeError, ValueError):
        raise ConfigError(f"--threads must be a positive integer or auto, got {value!r}") from None
    if n <= 0:
        raise ConfigError(f"--threads must be positive, got {n}")
    return n


class ThreadTuner:
    """Runs updates, choosing the thread count by timing them.

    Every ``period`` updates (and first thing), ``probe`` updates run at each candidate count
    (after one untimed update that warms that pool up); the count with the lowest median
    update time is kept until the next probe. A probe may span several :meth:`run` calls
    (episode ends). A candidate whose probe already took twice as long as the best one's
    whole probe is cut short: a 30×-slower setting costs a few updates, not ``probe``.
    Between probes, ``slow_updates`` updates in a row that each take more than
    ``slow_factor`` × the chosen count's probe time (another process took a core) start a
    new probe at once.
    """

    def __init__(
        self,
        candidates: list[int],
        probe: int = 12,
        period: int = 20_000,
        slow_factor: float = 3.0,
        slow_updates: int = 5,
    ) -> None:
        if not candidates or any(c <= 0 for c in candidates):
            raise ValueError(f"thread candidates must be positive, got {candidates}")
        self.candidates = candidates
        self.probe = probe
        self.period = period
        self.slow_factor = slow_factor
        self.slow_updates = slow_updates
        self.probes = 0
        """Probes completed so far."""
        self._slow = 0  # consecutive slow updates since the last probe
        self.current = candidates[0]
        self.timings: dict[int, float] = {}
        """Median seconds per update of each candidate at the last complete probe."""
        self._since_probe = period  # the first update starts a probe
        self._probing: int | None = None  # index into candidates while probing
        self._times: list[float] | None = None  # None: the next update is the warm-up
        self._pending: dict[int, float] = {}

    def run(self, n: int, update: Callable[[int], object]) -> None:
        """Calls ``update(i)`` for i in 0..n-1, each at the thread count the tuner picks."""
        for i in range(n):
            if self._probing is None and self._since_probe >= self.period:
                self._probing, self._times, self._pending = 0, None, {}
            count = self.current if self._probing is None else self.candidates[self._probing]
            if torch.get_num_threads() != count:
                torch.set_num_threads(count)
            t0 = time.perf_counter()
            update(i)
            self._record(time.perf_counter() - t0)

    def _record(self, seconds: float) -> None:
        if self._probing is None:
            self._since_probe += 1
            if self.current in self.timings:
                slow = seconds > self.slow_factor * self.timings[self.current]
                self._slow = self._slow + 1 if slow else 0
                if self._slow >= self.slow_updates:
                    self._since_probe = self.period  # the next update starts a probe
            return
        if self._times is None:  # warm-up update of this candidate
            self._times = []
            return
        self._times.append(seconds)
        best = min(self._pending.values(), default=float("inf"))
        if len(self._times) < self.probe and sum(self._times) < 2 * best * self.probe:
            return
        self._pending[self.candidates[self._probing]] = statistics.median(self._times)
        self._probing, self._times = self._probing + 1, None
        if self._probing == len(self.candidates):
            self.timings = self._pending
            self.current = min(self.timings, key=self.timings.__getitem__)
            self._probing, self._since_probe, self._slow = None, 0, 0
            self.probes += 1
