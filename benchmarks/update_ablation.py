"""Benchmark: what each update optimisation gains, switched off one at a time.

Isolated updates (fixed batch of 100, paper sizes), variants in alternating rounds::

    python benchmarks/update_ablation.py --threads 1

Variants are made by swapping module-level helpers back to the straightforward version:
``frozen`` → no-op (the actor step then also computes the critics' weight gradients),
``gru_last`` → ``nn.GRU`` (generic RNN, hidden matmul at step 1 from h0 = 0 included), and
``make_adam`` → stock ``torch.optim.Adam(fused=True)`` instead of ``LeanFusedAdam``, and
the networks' ReLUs switched from in place to out of place.
Denormals are flushed in every variant, as the Trainer does.
"""

from __future__ import annotations

import argparse
import contextlib
import statistics
import sys
from pathlib import Path
from typing import Any

import torch

import bipedbench.agents.atd3 as atd3_mod
import bipedbench.agents.atd3_rnn as rnn_mod
import bipedbench.agents.td3 as td3_mod

sys.path.insert(0, str(Path(__file__).parent))
from flops import update_flops
from isolated_update import update_rate

ORIGINAL = {"frozen": td3_mod.frozen, "gru_last": rnn_mod.gru_last, "make_adam": td3_mod.make_adam}


def _stock_adam(params: Any, lr: float) -> torch.optim.Adam:
    return torch.optim.Adam(list(params), lr=lr, fused=True)


def _no_freeze(params: Any) -> contextlib.AbstractContextManager[None]:
    return contextlib.nullcontext()


def _nn_gru(gru: torch.nn.GRU, obs: torch.Tensor) -> torch.Tensor:
    return gru(obs)[0][:, -1]


_DEFAULT = " + frozen critics + lean Adam + in-place ReLU (default)"
VARIANTS: dict[str, tuple[str, bool, bool, bool, bool]] = {
    # name: (agent, frozen critics, unrolled GRU, lean Adam, in-place ReLU); each agent's
    # optimisations are switched on one after another, its last variant is the default.
    "td3 plain": ("td3", False, True, False, False),
    "td3 + frozen critics": ("td3", True, True, False, False),
    "td3 + frozen critics + lean Adam": ("td3", True, True, True, False),
    f"td3{_DEFAULT}": ("td3", True, True, True, True),
    "atd3 plain": ("atd3", False, True, False, False),
    "atd3 + frozen critics": ("atd3", True, True, False, False),
    "atd3 + frozen critics + lean Adam": ("atd3", True, True, True, False),
    f"atd3{_DEFAULT}": ("atd3", True, True, True, True),
    "atd3_rnn nn.GRU (straightforward)": ("atd3_rnn", False, False, False, False),
    "atd3_rnn nn.GRU + frozen critics": ("atd3_rnn", True, False, False, False),
    "atd3_rnn unrolled GRU": ("atd3_rnn", False, True, False, False),
    "atd3_rnn unrolled GRU + frozen critics": ("atd3_rnn", True, True, False, False),
    "atd3_rnn unrolled GRU + frozen critics + lean Adam": ("atd3_rnn", True, True, True, False),
    f"atd3_rnn unrolled GRU{_DEFAULT}": ("atd3_rnn", True, True, True, True),
}


def _out_of_place_relus(agent: Any) -> None:
    for name in ("actor", "q1", "q2", "actor_target", "q1_target", "q2_target"):
        for module in getattr(agent, name).modules():
            if isinstance(module, torch.nn.ReLU):
                module.inplace = False


def rate(
    agent: str, frozen: bool, unrolled: bool, lean: bool, inplace: bool, seconds: float
) -> float:
    """Isolated updates/s with the given helpers swapped in."""
    freeze = ORIGINAL["frozen"] if frozen else _no_freeze
    for mod in (td3_mod, atd3_mod, rnn_mod):
        mod.frozen = freeze  # type: ignore[assignment]
        mod.make_adam = ORIGINAL["make_adam"] if lean else _stock_adam  # type: ignore[assignment]
    rnn_mod.gru_last = ORIGINAL["gru_last"] if unrolled else _nn_gru  # type: ignore[assignment]
    return update_rate(agent, seconds, prepare=None if inplace else _out_of_place_relus)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--threads", type=int, default=None)
    parser.add_argument("--rounds", type=int, default=2)
    parser.add_argument("--seconds", type=float, default=3.0)
    args = parser.parse_args()
    if args.threads:
        torch.set_num_threads(args.threads)
    torch.set_flush_denormal(True)
    results: dict[str, list[float]] = {name: [] for name in VARIANTS}
    for _ in range(args.rounds):
        for name, (agent, *flags) in VARIANTS.items():
            results[name].append(rate(agent, *flags, args.seconds))
    print(f"{torch.get_num_threads()} threads, medians of {args.rounds} alternating rounds")
    print("| variant | updates/s | GFLOP/s (useful) | × first variant of the agent |")
    print("|---|---|---|---|")
    first: dict[str, float] = {}
    for name, (agent, *_) in VARIANTS.items():
        r = statistics.median(results[name])
        first.setdefault(agent, r)
        gflops = update_flops(agent) * r / 1e9
        print(f"| {name} | {r:.1f} | {gflops:.1f} | {r / first[agent]:.2f}× |")


if __name__ == "__main__":
    main()
