"""Benchmark: where an update's time goes, and how close to the matmul peak it could get.

Isolated updates (fixed batch of 100, paper sizes, denormals flushed, as in
``update_ablation.py``) of TD3, ATD3 and ATD3_RNN, split into:

- **matmuls**: every matrix-multiply call of the update (forward and backward), each timed
  on its own from inside a ``TorchDispatchMode`` (the ATen call below Python: the kernel,
  its output allocation and dispatch);
- **optimiser and targets**: the fused Adam kernels and the target networks' lerp, which
  stream every parameter and its state through memory once per step;
- **rest**: the uninstrumented update time minus both: element-wise ops, autograd,
  Python and per-op dispatch.

For each part it prints the share of the update and three fractions of the 1024³ fp32 matmul
rate measured in the same run: the update as it is (useful FLOPs from ``flops.py`` over the
whole update time, as ``train_throughput.py`` reports it), the ceiling if the rest cost
nothing (FLOPs over matmuls + optimiser and targets) and the matmuls alone. It also replays
each distinct matmul call (same shapes and strides) in a hot loop, to compare the rate of the
calls inside the update with the rate the same shapes reach in isolation. Usage::

    python benchmarks/update_breakdown.py --threads 1            # prints the tables
    python benchmarks/update_breakdown.py --threads 1 --write    # also updates RESULTS.md
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from collections import defaultdict
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import torch
from torch.utils._python_dispatch import TorchDispatchMode

sys.path.insert(0, str(Path(__file__).parent))
from flops import update_flops
from isolated_update import calls_per_second, random_batch
from results_file import update_results
from train_throughput import cpu_model, peak_at

from bipedbench.agents import get_agent

AGENTS = ("td3", "atd3", "atd3_rnn")
aten = torch.ops.aten
MATMULS = {aten.mm.default, aten.addmm.default, aten.bmm.default, aten.baddbmm.default}
MATMULS |= {aten.mv.default, aten.addmv.default, aten.dot.default}
STREAMING = {aten._fused_adam_.default, aten._foreach_lerp_.Scalar}
START, END = "<!-- update_breakdown:start -->", "<!-- update_breakdown:end -->"


def matmul_flops(func: Any, args: tuple[Any, ...]) -> float:
    """2·M·K·N of one matmul call (batched calls: times the batch)."""
    a, b = _operands(args)
    if a.dim() == 1 and b.dim() == 1:
        return 2.0 * a.numel()
    if b.dim() == 1:  # matrix-vector
        return 2.0 * a.shape[0] * a.shape[1]
    batch = a.shape[0] if a.dim() == 3 else 1
    return 2.0 * batch * a.shape[-2] * a.shape[-1] * b.shape[-1]


def _operands(args: tuple[Any, ...]) -> tuple[torch.Tensor, torch.Tensor]:
    tensors = [t for t in args if isinstance(t, torch.Tensor)]
    return tensors[-2], tensors[-1]  # addmm/baddbmm/addmv: (bias, a, b)


@dataclass
class Recorder(TorchDispatchMode):
    """Times the matmul and streaming calls of the code run inside it."""

    matmul_ns: float = 0.0
    streaming_ns: float = 0.0
    matmul_flops: float = 0.0
    calls: dict[tuple[Any, ...], tuple[Any, tuple[Any, ...], dict[str, Any]]] = field(
        default_factory=dict
    )
    counts: dict[tuple[Any, ...], int] = field(default_factory=lambda: defaultdict(int))

    def __post_init__(self) -> None:
        super().__init__()

    def __torch_dispatch__(self, func: Any, types: Any, args: Any = (), kwargs: Any = None) -> Any:
        kwargs = kwargs or {}
        if func not in MATMULS and func not in STREAMING:
            return func(*args, **kwargs)
        t0 = time.perf_counter_ns()
        out = func(*args, **kwargs)
        dt = time.perf_counter_ns() - t0
        if func in STREAMING:
            self.streaming_ns += dt
            return out
        self.matmul_ns += dt
        self.matmul_flops += matmul_flops(func, args)
        key = (func, *((tuple(t.shape), t.stride()) for t in args if isinstance(t, torch.Tensor)))
        self.calls.setdefault(key, (func, args, kwargs))
        self.counts[key] += 1
        return out


@dataclass
class Breakdown:
    agent: str
    update_ms: float
    matmul_ms: float
    streaming_ms: float
    useful_gflop: float
    matmul_gflop: float
    in_situ_gflops: float
    isolated_gflops: float
    peak: float

    @property
    def rest_ms(self) -> float:
        return self.update_ms - self.matmul_ms - self.streaming_ms

    def parts(self) -> tuple[float, float, float]:
        """Matmuls, optimiser and targets, rest (ms per update)."""
        return self.matmul_ms, self.streaming_ms, self.rest_ms

    def pct(self, ms: float) -> float:
        """% of the peak that the useful FLOPs reach in ``ms`` per update."""
        return 100.0 * self.useful_gflop / (ms / 1e3) / self.peak


def hot_seconds(call: tuple[Any, tuple[Any, ...], dict[str, Any]], reps: int = 30) -> float:
    """Seconds per call of one recorded matmul call repeated back to back (hot caches)."""
    func, args, kwargs = call
    for _ in range(3):
        func(*args, **kwargs)
    t0 = time.perf_counter()
    for _ in range(reps):
        func(*args, **kwargs)
    return (time.perf_counter() - t0) / reps


def breakdown(agent: str, seconds: float, rounds: int, peak: float) -> Breakdown:
    cls = get_agent(agent)
    torch.manual_seed(0)
    model = cls(22, 6, cls.config_class(), torch.device("cpu"))
    batch = random_batch(model.window)
    update: Callable[[], object] = lambda: model.update(batch)  # noqa: E731
    rate = statistics.median(calls_per_second(update, seconds) for _ in range(rounds))
    n = 2 * max(10, int(rate * seconds / 4))  # even: as many actor steps as the delay gives
    recorder = Recorder()
    with recorder:
        for _ in range(n):
            update()
    # The same calls replayed hot, weighted by how often the update makes each.
    isolated = 0.0
    for key, call in recorder.calls.items():
        isolated += hot_seconds(call) * recorder.counts[key] / n
    matmul_gflop = recorder.matmul_flops / n / 1e9
    return Breakdown(
        agent=agent,
        update_ms=1e3 / rate,
        matmul_ms=recorder.matmul_ns / n / 1e6,
        streaming_ms=recorder.streaming_ns / n / 1e6,
        useful_gflop=update_flops(agent) / 1e9,
        matmul_gflop=matmul_gflop,
        in_situ_gflops=matmul_gflop / (recorder.matmul_ns / n / 1e9),
        isolated_gflops=matmul_gflop / isolated,
        peak=peak,
    )


def table(rows: list[Breakdown]) -> str:
    lines = [
        "| agent | update | matmuls | optimiser + targets | rest | % of peak: update | "
        "without the rest | matmuls alone | matmul GFLOP per update: useful / run | "
        "matmul GFLOP/s in the update / same calls hot |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for b in rows:
        parts = [f"{ms:.2f} ms ({100 * ms / b.update_ms:.0f} %)" for ms in b.parts()]
        lines.append(
            f"| {b.agent} | {b.update_ms:.2f} ms | {' | '.join(parts)} | "
            f"{b.pct(b.update_ms):.0f} % | "
            f"{b.pct(b.matmul_ms + b.streaming_ms):.0f} % | {b.pct(b.matmul_ms):.0f} % | "
            f"{b.useful_gflop:.3f} / {b.matmul_gflop:.3f} | "
            f"{b.in_situ_gflops:.0f} / {b.isolated_gflops:.0f} |"
        )
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--seconds", type=float, default=2.0)
    parser.add_argument("--agents", default=",".join(AGENTS))
    parser.add_argument("--write", action="store_true", help="update benchmarks/RESULTS.md")
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    torch.set_flush_denormal(True)
    load = ", ".join(f"{x:.2f}" for x in os.getloadavg())
    peaks = [peak_at(args.threads)]
    rows = [breakdown(a, args.seconds, args.rounds, peaks[0]) for a in args.agents.split(",")]
    peaks.append(peak_at(args.threads))
    peak = max(peaks)
    for b in rows:
        b.peak = peak
    command = "python benchmarks/update_breakdown.py " + " ".join(sys.argv[1:])
    text = (
        f"{START}\n## Where an update's time goes\n\n"
        f"Command: `{command.replace(' --write', '').strip()}`. Machine: {cpu_model()}, "
        f"load average {load} at the start; torch {torch.__version__}, {args.threads} "
        f"thread(s). fp32 1024³ matmul: {peak:.0f} GFLOP/s (the better of the start "
        f"{peaks[0]:.0f} and the end {peaks[1]:.0f}). Update times: medians of "
        f"{args.rounds} rounds of {args.seconds:g} s, uninstrumented; the parts are timed in "
        "a separate instrumented pass (see the script's docstring).\n\n"
        f"{table(rows)}\n{END}"
    )
    print(text)
    if args.write:
        print(f"wrote {update_results(text, START, END)}")


if __name__ == "__main__":
    main()
