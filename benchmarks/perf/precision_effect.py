"""Benchmark: what ``--matmul-precision medium`` (bf16 multiplies) does to updates and learning.

1. One update from the same agent state and batch at each precision: relative difference of
   the critic loss and of the critic gradients (bf16 rounds matmul inputs to 8 mantissa bits,
   accumulation stays fp32).
2. Seed-matched training runs at both precisions (same seeds, same everything else), their
   evaluation returns::

       python -m benchmarks.perf.precision_effect --agent td3 --steps 60000 --seeds 0,1 --write

One seed-matched pair is not a learning-quality verdict: RL returns differ more between seeds
than this, so the table shows whether the bf16 runs stay within that spread.
"""

from __future__ import annotations

import argparse
import copy
import csv
import sys
import tempfile
import time
from pathlib import Path

import torch

from benchmarks.lib.isolated_update import random_batch
from benchmarks.lib.results_file import update_results
from bipedbench.agents import get_agent
from bipedbench.training.config import EnvConfig, RunConfig, TrainConfig
from bipedbench.training.loop import Trainer

MARK_START, MARK_END = "<!-- precision_effect:start -->", "<!-- precision_effect:end -->"
ENV_ID = "bipedbench/Walker2d-mujoco-v0"


def update_difference(agent: str) -> tuple[float, float]:
    """Relative difference (loss, gradient norm) of one critic step, bf16 vs fp32 matmuls."""
    cls = get_agent(agent)
    torch.manual_seed(0)
    model = cls(22, 6, cls.config_class(), torch.device("cpu"))
    w = model.window
    batch = random_batch(w, seed=1)
    out = {}
    for precision in ("highest", "medium"):
        torch.set_float32_matmul_precision(precision)
        m = copy.deepcopy(model)
        torch.manual_seed(5)
        loss = m.update(batch)["critic_loss"]
        grads = torch.cat([p.grad.flatten() for p in m.critic_params])
        out[precision] = (loss, grads)
    torch.set_float32_matmul_precision("highest")
    (l32, g32), (l16, g16) = out["highest"], out["medium"]
    return float((l16 - l32).abs() / l32.abs()), float((g16 - g32).norm() / g32.norm())


def train(agent: str, precision: str, steps: int, seed: int) -> tuple[list[dict], float]:
    """A training run; its evaluations.csv rows and wall time."""
    config = RunConfig(
        agent=agent,
        train=TrainConfig(steps=steps, seed=seed),
        env=EnvConfig(None, None, ENV_ID),
        device="cpu",
        matmul_precision=precision,
    )
    trainer = Trainer(config, threads=1)
    with tempfile.TemporaryDirectory() as tmp:
        run = Path(tmp) / "run"
        trainer.start(run)
        t0 = time.perf_counter()
        trainer.run(progress=False)
        wall = time.perf_counter() - t0
        with (run / "evaluations.csv").open() as f:
            rows = list(csv.DictReader(f))
    return rows, wall


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--agent", default="td3")
    parser.add_argument("--steps", type=int, default=60_000)
    parser.add_argument("--seeds", default="0,1")
    parser.add_argument("--write", action="store_true")
    args = parser.parse_args()
    torch.set_num_threads(1)

    lines = ["| agent | critic loss, relative difference | critic gradient, relative difference |"]
    lines.append("|---|---|---|")
    for agent in ("td3", "atd3", "atd3_rnn"):
        dl, dg = update_difference(agent)
        lines.append(f"| {agent} | {dl:.1e} | {dg:.1e} |")
        print(lines[-1], flush=True)

    runs = ["| seed | precision | final return | best return (step) | wall time |"]
    runs.append("|---|---|---|---|---|")
    for seed in (int(s) for s in args.seeds.split(",")):
        for precision in ("highest", "medium"):
            rows, wall = train(args.agent, precision, args.steps, seed)
            best = max(rows, key=lambda r: float(r["mean_return"]))
            last = rows[-1]
            runs.append(
                f"| {seed} | {precision} | {float(last['mean_return']):.1f} ± "
                f"{float(last['std_return']):.1f} | {float(best['mean_return']):.1f} "
                f"({best['step']}) | {wall / 60:.1f} min |"
            )
            print(runs[-1], flush=True)
    if args.write:
        command = "python -m benchmarks.perf.precision_effect " + " ".join(sys.argv[1:])
        section = "\n".join(
            [
                MARK_START,
                "## bf16 matmuls (`--matmul-precision medium`): effect on updates and learning",
                "",
                f"Command: `{command.strip()}` (one thread per run). One critic step from the "
                "same state and batch (paper sizes, batch 100), bf16 vs fp32 matmuls:",
                "",
                *lines,
                "",
                f"Seed-matched {args.agent} runs on `{ENV_ID}`, {args.steps} steps (10,000 "
                "random), evaluations every 5,000 steps (10 episodes, r^d):",
                "",
                *runs,
                MARK_END,
            ]
        )
        update_results(section, MARK_START, MARK_END)


if __name__ == "__main__":
    main()
