"""Benchmark: what each update optimisation gains, switched off one at a time.

Isolated updates (fixed batch of 100, paper sizes)::

    python benchmarks/update_ablation.py --threads 1

Variants are made by swapping module-level helpers back to the straightforward version:
``frozen`` → no-op (the actor step then also computes the critics' weight gradients);
``gru_last`` → ``nn.GRU`` (generic RNN, hidden matmul at step 1 from h0 = 0 included) or
the unrolled GRU with one ``(B, T, 3H)`` input projection sliced per step (the previous
default); ``make_adam`` → stock ``torch.optim.Adam(fused=True)`` instead of
``LeanFusedAdam``; the networks' ReLUs out of place instead of in place. Denormals are
flushed in every variant, as the Trainer does.

Each agent's variants live side by side and take turns in short blocks of updates (ABBA
order); every speed-up is the median over blocks of a ratio taken within one block, so a
load change on a shared machine, which lasts longer than a block, hits both sides alike.
"""

from __future__ import annotations

import argparse
import contextlib
import statistics
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import torch
import torch.nn.functional as F

import bipedbench.agents.atd3 as atd3_mod
import bipedbench.agents.atd3_rnn as rnn_mod
import bipedbench.agents.td3 as td3_mod
from bipedbench.agents import get_agent
from bipedbench.agents.common import Batch

sys.path.insert(0, str(Path(__file__).parent))
from flops import update_flops
from isolated_update import interleaved_seconds, median_speedup, random_batch

ORIGINAL = {"frozen": td3_mod.frozen, "make_adam": td3_mod.make_adam}


def _stock_adam(params: Any, lr: float) -> torch.optim.Adam:
    return torch.optim.Adam(list(params), lr=lr, fused=True)


def _no_freeze(params: Any) -> contextlib.AbstractContextManager[None]:
    return contextlib.nullcontext()


def _nn_gru(gru: torch.nn.GRU, obs: torch.Tensor) -> torch.Tensor:
    return gru(obs)[0][:, -1]


def _sliced_projection_gru(gru: torch.nn.GRU, obs: torch.Tensor) -> torch.Tensor:
    """``gru_last`` as it was: every step's input projection sliced from one matmul."""
    gates_in = F.linear(obs, gru.weight_ih_l0, gru.bias_ih_l0)  # (B, T, 3H): r, z, n
    b_hr, b_hz, b_hn = gru.bias_hh_l0.chunk(3)
    i_r, i_z, i_n = gates_in[:, 0].chunk(3, dim=-1)
    r, z = torch.sigmoid(i_r + b_hr), torch.sigmoid(i_z + b_hz)
    h = (1.0 - z) * torch.tanh(i_n + r * b_hn)
    for t in range(1, obs.shape[1]):
        i_r, i_z, i_n = gates_in[:, t].chunk(3, dim=-1)
        h_r, h_z, h_n = F.linear(h, gru.weight_hh_l0, gru.bias_hh_l0).chunk(3, dim=-1)
        r, z = torch.sigmoid(i_r + h_r), torch.sigmoid(i_z + h_z)
        h = (1.0 - z) * torch.tanh(i_n + r * h_n) + z * h
    return h


GRUS = {"nn": _nn_gru, "sliced": _sliced_projection_gru, "unrolled": rnn_mod.gru_last}


_REST = " + frozen critics + lean Adam + in-place ReLU"
VARIANTS: dict[str, tuple[str, bool, str, bool, bool]] = {
    # name: (agent, frozen critics, GRU, lean Adam, in-place ReLU); each agent's rows add one
    # optimisation to the row before, its last row is the default.
    "td3 plain": ("td3", False, "unrolled", False, False),
    "td3 + frozen critics": ("td3", True, "unrolled", False, False),
    "td3 + frozen critics + lean Adam": ("td3", True, "unrolled", True, False),
    f"td3{_REST} (default)": ("td3", True, "unrolled", True, True),
    "atd3 plain": ("atd3", False, "unrolled", False, False),
    "atd3 + frozen critics": ("atd3", True, "unrolled", False, False),
    "atd3 + frozen critics + lean Adam": ("atd3", True, "unrolled", True, False),
    f"atd3{_REST} (default)": ("atd3", True, "unrolled", True, True),
    "atd3_rnn nn.GRU (straightforward)": ("atd3_rnn", False, "nn", False, False),
    "atd3_rnn nn.GRU + frozen critics": ("atd3_rnn", True, "nn", False, False),
    "atd3_rnn unrolled GRU (sliced input projection) + frozen critics": (
        "atd3_rnn", True, "sliced", False, False
    ),
    "… + lean Adam": ("atd3_rnn", True, "sliced", True, False),
    "… + in-place ReLU (the previous default)": ("atd3_rnn", True, "sliced", True, True),
    "… + per-step input projection (default)": ("atd3_rnn", True, "unrolled", True, True),
}  # fmt: skip


def _out_of_place_relus(agent: Any) -> None:
    for name in ("actor", "q1", "q2", "actor_target", "q1_target", "q2_target"):
        for module in getattr(agent, name).modules():
            if isinstance(module, torch.nn.ReLU):
                module.inplace = False


def _swap_helpers(frozen: bool, gru: str, lean: bool) -> None:
    """Point the agent modules' helpers at the variant's versions."""
    for mod in (td3_mod, atd3_mod, rnn_mod):
        mod.frozen = ORIGINAL["frozen"] if frozen else _no_freeze  # type: ignore[assignment]
        mod.make_adam = ORIGINAL["make_adam"] if lean else _stock_adam  # type: ignore[assignment]
    rnn_mod.gru_last = GRUS[gru]  # type: ignore[assignment]


@dataclass
class Variant:
    """One variant's agent (built with its helpers) and its per-block update times."""

    name: str
    flags: tuple[bool, str, bool, bool]
    model: Any
    batch: Batch
    seconds: list[float] = field(default_factory=list)

    @classmethod
    def build(
        cls, name: str, agent: str, frozen: bool, gru: str, lean: bool, inplace: bool
    ) -> Variant:
        _swap_helpers(frozen, gru, lean)  # make_adam is called in the constructor
        agent_cls = get_agent(agent)
        torch.manual_seed(0)
        model = agent_cls(22, 6, agent_cls.config_class(), torch.device("cpu"))
        if not inplace:
            _out_of_place_relus(model)
        return cls(name, (frozen, gru, lean, inplace), model, random_batch(model.window))

    def run(self, n: int) -> None:
        """``n`` updates with the variant's helpers swapped in."""
        _swap_helpers(*self.flags[:3])
        for _ in range(n):
            self.model.update(self.batch)


def measure(variants: list[Variant], blocks: int, block_seconds: float) -> None:
    """Fills each variant's per-block update times (``interleaved_seconds``)."""
    probe = variants[0]
    probe.run(2)
    t0 = time.perf_counter()
    probe.run(4)
    per_update = (time.perf_counter() - t0) / 4
    n = 2 * max(1, round(block_seconds / per_update / 2))  # even: whole actor-step cycles
    times = interleaved_seconds([v.run for v in variants], blocks, n)
    for v, seconds in zip(variants, times, strict=True):
        v.seconds = seconds


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--threads", type=int, default=None)
    parser.add_argument("--blocks", type=int, default=30)
    parser.add_argument("--block-seconds", type=float, default=0.15)
    args = parser.parse_args()
    if args.threads:
        torch.set_num_threads(args.threads)
    torch.set_flush_denormal(True)
    groups: dict[str, list[Variant]] = {}
    for name, (agent, *flags) in VARIANTS.items():
        groups.setdefault(agent, []).append(Variant.build(name, agent, *flags))
    for variants in groups.values():
        measure(variants, args.blocks, args.block_seconds)
    print(
        f"{torch.get_num_threads()} threads; per agent {args.blocks} blocks of "
        f"≈ {args.block_seconds:g} s per variant in ABBA order; medians over blocks"
    )
    print("| variant | updates/s | GFLOP/s (useful) | × previous row | × first variant |")
    print("|---|---|---|---|---|")
    for agent, variants in groups.items():
        for prev, v in zip([variants[0], *variants], variants, strict=False):
            r = 1.0 / statistics.median(v.seconds)
            gflops = update_flops(agent) * r / 1e9
            step = "—" if v is prev else f"{median_speedup(prev.seconds, v.seconds):.2f}×"
            total = median_speedup(variants[0].seconds, v.seconds)
            print(f"| {v.name} | {r:.1f} | {gflops:.1f} | {step} | {total:.2f}× |")


if __name__ == "__main__":
    main()
