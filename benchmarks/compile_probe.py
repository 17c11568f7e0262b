"""Probe: ATD3_RNN isolated update rate eager vs ``nn.Module.compile`` of every network.

python benchmarks/compile_probe.py --threads 1
"""

from __future__ import annotations

import argparse
import time

import torch

from bipedbench.agents import get_agent
from bipedbench.agents.common import Batch

NETWORKS = ("actor", "q1", "q2", "actor_target", "q1_target", "q2_target")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--threads", type=int, default=None)
    parser.add_argument("--seconds", type=float, default=4.0)
    args = parser.parse_args()
    if args.threads:
        torch.set_num_threads(args.threads)
    cls = get_agent("atd3_rnn")
    torch.manual_seed(0)
    model = cls(22, 6, cls.config_class(), torch.device("cpu"))
    b = Batch(
        torch.randn(100, 2, 22),
        torch.rand(100, 6) * 2 - 1,
        torch.randn(100),
        torch.randn(100, 2, 22),
        torch.ones(100),
    )

    def rate() -> float:
        for _ in range(4):
            model.update(b)
        n, t0 = 0, time.perf_counter()
        while time.perf_counter() - t0 < args.seconds:
            model.update(b)
            n += 1
        return n / (time.perf_counter() - t0)

    print(f"eager: {rate():.1f} updates/s")
    t0 = time.perf_counter()
    for name in NETWORKS:
        getattr(model, name).compile(dynamic=False)
    for _ in range(4):
        model.update(b)
    print(f"compile + first updates: {time.perf_counter() - t0:.1f} s")
    print(f"compiled: {rate():.1f} updates/s")


if __name__ == "__main__":
    main()
