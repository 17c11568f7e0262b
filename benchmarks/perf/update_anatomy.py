"""Benchmark: where an update's time goes, and how close to the matmul peak it could get.

Isolated updates (fixed batch of 100, paper sizes, denormals flushed, as in
the removed ``update_ablation.py``) of TD3, ATD3 and ATD3_RNN, split into:

- **matmuls**: every matrix-multiply call of the update (forward and backward), each timed
  on its own from inside a ``TorchDispatchMode`` (the ATen call below Python: the kernel,
  its output allocation and dispatch);
- **optimiser and targets**: the fused Adam kernels and the target networks' lerp, which
  stream every parameter and its state through memory once per step;
- **rest**: the uninstrumented update time minus both: element-wise ops, autograd,
  Python and per-op dispatch.

Each agent runs in blocks (so that a change in this host's load hits every part alike): a
block times plain updates, then as many instrumented ones, then replays each distinct
matmul call of them (same shapes and strides) back to back with hot caches, then measures
the 1024³ fp32 matmul rate. The table gives medians over blocks of each part's time and
share, and of three fractions of the block's own matmul rate: the update as it is (useful
FLOPs from ``isolated_update.update_flops`` over the whole update time, as
``train_throughput.py`` reports it),
the ceiling if the rest cost nothing (over matmuls + optimiser and targets) and the matmuls
alone; and the matmul rate inside the update against the hot replay. Usage::

    python -m benchmarks.perf.update_anatomy --threads 1            # prints the tables
    python -m benchmarks.perf.update_anatomy --threads 1 --write    # also updates RESULTS.md
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
import types
from collections import defaultdict
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import torch
from torch.utils._python_dispatch import TorchDispatchMode

from benchmarks.lib.isolated_update import random_batch, update_flops
from benchmarks.lib.results_file import update_results
from benchmarks.perf.train_throughput import cpu_model, matmul_gflops
from bipedbench.agents import get_agent
from bipedbench.agents.common import Batch
from bipedbench.agents.seed_stack import SeedStack

AGENTS = ("td3", "atd3", "atd3_rnn")
aten = torch.ops.aten
MATMULS = {aten.mm.default, aten.addmm.default, aten.bmm.default, aten.baddbmm.default}
MATMULS |= {aten.mv.default, aten.addmv.default, aten.dot.default}
STREAMING = {aten._fused_adam_.default, aten._foreach_lerp_.Scalar}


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
class Block:
    """One block's measurements (ms per update, GFLOP/s)."""

    update_ms: float
    matmul_ms: float
    streaming_ms: float
    hot_matmul_ms: float
    peak: float

    @property
    def rest_ms(self) -> float:
        return self.update_ms - self.matmul_ms - self.streaming_ms


@dataclass
class Breakdown:
    """An agent's blocks and its matmul FLOPs per update (useful and actually run)."""

    agent: str
    useful_gflop: float
    matmul_gflop: float
    blocks: list[Block]

    def row(self) -> str:
        """The table row: medians over blocks, each ratio taken within its block."""

        def median(f: Callable[[Block], float]) -> float:
            return statistics.median(f(b) for b in self.blocks)

        def pct_of_peak(b: Block, ms: float) -> float:
            return 100.0 * self.useful_gflop / (ms / 1e3) / b.peak

        def part(f: Callable[[Block], float]) -> str:
            return f"{median(f):.2f} ms ({median(lambda b: 100 * f(b) / b.update_ms):.0f} %)"

        cells = [
            self.agent,
            f"{median(lambda b: b.update_ms):.2f} ms",
            part(lambda b: b.matmul_ms),
            part(lambda b: b.streaming_ms),
            part(lambda b: b.rest_ms),
            f"{median(lambda b: pct_of_peak(b, b.update_ms)):.0f} %",
            f"{median(lambda b: pct_of_peak(b, b.matmul_ms + b.streaming_ms)):.0f} %",
            f"{median(lambda b: pct_of_peak(b, b.matmul_ms)):.0f} %",
            f"{self.useful_gflop:.3f} / {self.matmul_gflop:.3f}",
            f"{median(lambda b: self.matmul_gflop / b.matmul_ms * 1e3):.0f} / "
            f"{median(lambda b: self.matmul_gflop / b.hot_matmul_ms * 1e3):.0f}",
        ]
        return "| " + " | ".join(cells) + " |"


def hot_seconds(call: tuple[Any, tuple[Any, ...], dict[str, Any]], reps: int = 20) -> float:
    """Seconds per call of one recorded matmul call repeated back to back (hot caches)."""
    func, args, kwargs = call
    for _ in range(3):
        func(*args, **kwargs)
    t0 = time.perf_counter()
    for _ in range(reps):
        func(*args, **kwargs)
    return (time.perf_counter() - t0) / reps


def breakdown(agent: str, blocks: int, per_block: int, seeds: int = 1) -> Breakdown:
    """``blocks`` rounds of: ``per_block`` plain updates, as many recorded ones, the recorded
    matmul calls replayed hot, a short peak measurement (so a load change hits all alike).
    With ``seeds`` > 1: the stacked update of that many seeds (``bipedbench run --seeds``)."""
    cls = get_agent(agent)

    def build(seed: int) -> Any:
        torch.manual_seed(seed)
        return cls(22, 6, cls.config_class(), torch.device("cpu"))

    if seeds == 1:
        model = build(0)
        batch = random_batch(model.window)
    else:
        stack = SeedStack([build(s) for s in range(seeds)])
        parts = [random_batch(stack.agent.window, seed=s) for s in range(seeds)]
        fields = {
            k: torch.stack([getattr(b, k) for b in parts])
            for k in vars(parts[0])
            if k != "smoothing_noise"
        }
        batch = Batch(**fields, smoothing_noise=torch.randn(seeds, 100, 6))
        everyone = [True] * seeds

        # the stacked update, called like an agent's
        model = types.SimpleNamespace(update=lambda b: stack.step(everyone, b))

    for _ in range(10):
        model.update(batch)
    n = 2 * ((per_block + 1) // 2)  # even: as many actor steps as the policy delay gives
    measured: list[Block] = []
    flops = 0.0
    for _ in range(blocks):
        t0 = time.perf_counter()
        for _ in range(n):
            model.update(batch)
        update_s = (time.perf_counter() - t0) / n
        recorder = Recorder()
        with recorder:
            for _ in range(n):
                model.update(batch)
        hot_s = sum(hot_seconds(c) * recorder.counts[k] for k, c in recorder.calls.items()) / n
        flops = recorder.matmul_flops / n
        measured.append(
            Block(
                update_ms=update_s * 1e3,
                matmul_ms=recorder.matmul_ns / n / 1e6,
                streaming_ms=recorder.streaming_ns / n / 1e6,
                hot_matmul_ms=hot_s * 1e3,
                peak=matmul_gflops(1024, 1024, 1024, seconds=0.1),
            )
        )
    name = agent if seeds == 1 else f"{agent}, {seeds} seeds stacked"
    return Breakdown(name, seeds * update_flops(agent) / 1e9, flops / 1e9, measured)


def table(rows: list[Breakdown]) -> str:
    header = [
        "| agent | update | matmuls | optimiser + targets | rest | % of peak: update | "
        "without the rest | matmuls alone | matmul GFLOP per update: useful / run | "
        "matmul GFLOP/s in the update / same calls hot |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    return "\n".join(header + [r.row() for r in rows])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--blocks", type=int, default=15, help="measurement blocks per agent")
    parser.add_argument("--updates", type=int, default=20, help="updates per block and pass")
    parser.add_argument("--agents", default=",".join(AGENTS))
    parser.add_argument(
        "--seeds", type=int, default=1, help="break down the stacked update of N seeds"
    )
    parser.add_argument("--write", action="store_true", help="update benchmarks/RESULTS.md")
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    torch.set_flush_denormal(True)
    load = ", ".join(f"{x:.2f}" for x in os.getloadavg())
    agents = args.agents.split(",")
    rows = [breakdown(a, args.blocks, args.updates, args.seeds) for a in agents]
    peaks = [b.peak for r in rows for b in r.blocks]
    # one RESULTS.md section per thread count
    section = "update_anatomy" + ("" if args.threads == 1 else f"_{args.threads}threads")
    section += "" if args.seeds == 1 else f"_{args.seeds}seeds"
    start, end = f"<!-- {section}:start -->", f"<!-- {section}:end -->"
    command = "python -m benchmarks.perf.update_anatomy " + " ".join(sys.argv[1:])
    text = (
        f"{start}\n## Where an update's time goes, {args.threads} thread(s)"
        + ("" if args.seeds == 1 else f", {args.seeds} seeds stacked")
        + "\n\n"
        f"Command: `{command.replace(' --write', '').strip()}`. Machine: {cpu_model()}, "
        f"load average {load} at the start; torch {torch.__version__}, {args.threads} "
        f"thread(s). Each agent: {args.blocks} blocks of {args.updates} plain updates, "
        f"{args.updates} instrumented ones, a hot replay of their matmul calls and a 1024³ "
        f"fp32 matmul (in this run {min(peaks):.0f}–{max(peaks):.0f} GFLOP/s, median "
        f"{statistics.median(peaks):.0f}); the table gives medians over blocks, each "
        "percentage against its own block's matmul rate.\n\n"
        f"{table(rows)}\n{end}"
    )
    print(text)
    if args.write:
        print(f"wrote {update_results(text, start, end)}")


if __name__ == "__main__":
    main()
