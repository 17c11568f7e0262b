"""Batched seeds: is one stacked update of N seeds cheaper than N single-seed updates?

Two measurements, each side by side in one process:

- ``update`` (default): the isolated update at the paper's sizes (batch 100, Walker2d's
  22 observations and 6 actions) of one single-seed agent and of a SeedStack of N seeds,
  interleaved in ABBA blocks; per-seed speedup = N · t_single / t_stacked.
- ``--end-to-end``: ``bipedbench run``'s training loop on Walker2d-pybullet-v1 with the
  paper's reward: one single-seed run of S steps against one batched run of N seeds × S
  steps (one after the other, in this process); per-seed speedup = N · t_single / t_batched.

- ``--whole-machine``: what a user would run to train N seeds of TD3 on this machine, each
  S steps, all processes at once with one torch thread each: N SB3 TD3 processes; N
  bipedbench single-seed processes; one bipedbench process per core with the seeds batched.
  Wall time until the last process ends.

Both at ``--threads`` torch threads and the given matmul precisions (``highest`` = fp32,
``medium`` = bf16 multiplies). ``--write`` puts the table into RESULTS.md.

    python -m benchmarks.perf.batched_seeds --agents td3,atd3_rnn --seeds 1,2,5,10 --write
    python -m benchmarks.perf.batched_seeds --end-to-end --agents td3 --seeds 5 --steps 3000 --write
    python -m benchmarks.perf.batched_seeds --whole-machine --seeds 5 --steps 3000 --write
"""

from __future__ import annotations

import argparse
import csv
import os
import platform
import statistics
import sys
import tempfile
import time
from pathlib import Path

import torch

from benchmarks.lib.isolated_update import interleaved_seconds
from benchmarks.lib.results_file import update_results
from bipedbench.agents import get_agent
from bipedbench.agents.common import Batch
from bipedbench.agents.seed_stack import SeedStack

OBS, ACT, BATCH = 22, 6, 100


def make_batch(window: int, shape: tuple[int, ...], seed: int = 0) -> Batch:
    g = torch.Generator().manual_seed(seed)
    return Batch(
        obs=torch.randn(*shape, BATCH, window, OBS, generator=g),
        action=torch.rand(*shape, BATCH, ACT, generator=g) * 2 - 1,
        reward=torch.randn(*shape, BATCH, generator=g),
        next_obs=torch.randn(*shape, BATCH, window, OBS, generator=g),
        not_done=torch.ones(*shape, BATCH),
        smoothing_noise=torch.randn(*shape, BATCH, ACT, generator=g),
    )


def build(agent: str, seed: int):
    cls = get_agent(agent)
    torch.manual_seed(seed)
    return cls(OBS, ACT, cls.config_class(), torch.device("cpu"))


def update_times(agent: str, n: int, blocks: int, per_block: int) -> tuple[float, float]:
    """Median seconds of one single-seed update and of one stacked update of n seeds."""
    single = build(agent, 0)
    window = single.window
    one = make_batch(window, ())
    stack = SeedStack([build(agent, s) for s in range(n)])
    many = make_batch(window, (n,))
    everyone = [True] * n

    def run_single(calls: int) -> None:
        for _ in range(calls):
            single.update(one)

    def run_stacked(calls: int) -> None:
        for _ in range(calls):
            stack.step(everyone, many)

    times = interleaved_seconds([run_single, run_stacked], blocks, per_block)
    return statistics.median(times[0]), statistics.median(times[1])


def end_to_end_times(agent: str, n: int, steps: int, precision: str) -> tuple[float, float, float]:
    """Seconds of one single-seed run, of one batched run of n seeds, and the batched run's
    waste (the share of masked seed slots, from its batched.csv)."""
    from bipedbench.training import EnvConfig, RunConfig, TrainConfig, Trainer
    from bipedbench.training.batched import BatchedTrainer

    config = RunConfig(
        agent=agent,
        agent_config={},
        train=TrainConfig(
            steps=steps, start_steps=steps // 4, eval_every=10 * steps, eval_episodes=1
        ),
        env=EnvConfig("pybullet", "walker2d", None),
        reward="paper",
        matmul_precision=precision,
    )
    root = Path(tempfile.mkdtemp(prefix="batched_seeds_"))
    threads = torch.get_num_threads()
    single = Trainer(config, threads=threads)
    single.start(root / "single")
    t0 = time.perf_counter()
    single.run(progress=False)
    t_single = time.perf_counter() - t0
    batched = BatchedTrainer(config, list(range(n)), threads=threads)
    batched.start(root / "batched")
    t0 = time.perf_counter()
    batched.run(progress=False)
    t_batched = time.perf_counter() - t0
    with (root / "batched" / "batched.csv").open() as f:
        rows = list(csv.DictReader(f))
    slots = sum(int(r["seeds"]) * _window(rows, i) for i, r in enumerate(rows))
    updates = sum(int(r["updates"]) for r in rows)
    return t_single, t_batched, 1.0 - updates / slots if slots else float("nan")


def _window(rows: list[dict[str, str]], i: int) -> int:
    """Iterations covered by row i of batched.csv (its ``iterations`` is cumulative)."""
    return int(rows[i]["iterations"]) - (int(rows[i - 1]["iterations"]) if i else 0)


WHOLE_MACHINE_ENV = "v2"
SB3_WORKER = f"""
import sys, torch, gymnasium as gym
import bipedbench
sys.path.insert(0, {str(Path(__file__).resolve().parents[2])!r})  # the repository root
from benchmarks.lib.sb3_protocol import sb3_td3
torch.set_num_threads(1)
seed, steps = int(sys.argv[1]), int(sys.argv[2])
env = gym.make("bipedbench/Walker2d-pybullet-{WHOLE_MACHINE_ENV}")
sb3_td3(env, seed, steps // 4).learn(total_timesteps=steps)
"""


def seed_list(seeds: list[int]) -> str:
    """``--seeds`` text for these seeds (a bare number would mean a count)."""
    return ",".join(map(str, seeds)) if len(seeds) > 1 else f"{seeds[0]}-{seeds[0]}"


def whole_machine(n: int, steps: int, cores: int) -> list[tuple[str, float]]:
    """Wall seconds of each way to train n TD3 seeds of ``steps`` steps at once."""
    import subprocess

    root = Path(tempfile.mkdtemp(prefix="whole_machine_"))
    run = [sys.executable, "-m", "bipedbench.cli", "run", "--backend", "pybullet", "--agent"]
    run += ["td3", "--env-version", WHOLE_MACHINE_ENV, "--reward", "default", "--steps"]
    run += [str(steps), "--start-steps"]
    run += [str(steps // 4), "--eval-every", str(10 * steps), "--eval-episodes", "1"]
    run += ["--no-progress", "--threads"]

    def wall(commands: list[list[str]]) -> float:
        t0 = time.perf_counter()
        procs = [subprocess.Popen(c, stdout=subprocess.DEVNULL) for c in commands]
        if any(p.wait() != 0 for p in procs):
            raise RuntimeError(f"a process failed: {commands}")
        return time.perf_counter() - t0

    groups = [list(range(n))[i::cores] for i in range(min(cores, n))]
    return [
        (
            f"{n} SB3 TD3 processes",
            wall([[sys.executable, "-c", SB3_WORKER, str(s), str(steps)] for s in range(n)]),
        ),
        (
            f"{n} bipedbench single-seed processes",
            wall(
                [[*run, "1", "--seed", str(s), "--out", str(root / f"single{s}")] for s in range(n)]
            ),
        ),
        (
            f"{len(groups)} bipedbench processes, seeds batched "
            f"({' + '.join(str(len(g)) for g in groups)})",
            wall(
                [
                    [*run, "1", "--seeds", seed_list(g), "--out", str(root / f"batch{i}")]
                    for i, g in enumerate(groups)
                ]
            ),
        ),
        (
            f"1 bipedbench process, {n} seeds batched, {cores} torch threads",
            wall(
                [
                    [
                        *run,
                        str(cores),
                        "--seeds",
                        seed_list(list(range(n))),
                        "--out",
                        str(root / "all"),
                    ]
                ]
            ),
        ),
    ]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--agents", default="td3,atd3_rnn")
    parser.add_argument("--seeds", default="1,2,5,10", help="Numbers of stacked seeds N.")
    parser.add_argument("--precisions", default="highest,medium")
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--blocks", type=int, default=6, help="ABBA blocks (update mode).")
    parser.add_argument("--per-block", type=int, default=20, help="Timed updates per block.")
    parser.add_argument("--end-to-end", action="store_true")
    parser.add_argument("--whole-machine", action="store_true")
    parser.add_argument("--steps", type=int, default=3000, help="Steps per seed (end-to-end).")
    parser.add_argument("--write", action="store_true")
    parser.add_argument("--note", default="", help="The host's state, for the table's header.")
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    torch.set_flush_denormal(True)
    load = os.getloadavg()
    if args.whole_machine:
        write_whole_machine(args, load)
        return
    rows = []
    for precision in args.precisions.split(","):
        torch.set_float32_matmul_precision(precision)
        for agent in args.agents.split(","):
            for n in (int(x) for x in args.seeds.split(",")):
                waste = ""
                if args.end_to_end:
                    t1, tn, w = end_to_end_times(agent, n, args.steps, precision)
                    unit, scale, waste = "s", 1.0, f" {100 * w:.1f} % |"
                else:
                    t1, tn = update_times(agent, n, args.blocks, args.per_block)
                    unit, scale = "ms", 1e3
                row = (
                    f"| {agent} | {precision} | {n} | {t1 * scale:.2f} {unit} | "
                    f"{tn * scale:.2f} {unit} | {tn / t1:.2f}× | {n * t1 / tn:.2f}× |{waste}"
                )
                print(row, flush=True)
                rows.append(row)
    mode = "end-to-end" if args.end_to_end else "update"
    what = (
        f"one single-seed run of {args.steps:,} steps vs one batched run of N seeds × "
        f"{args.steps:,} steps (Walker2d-pybullet-v1, `--reward paper`, training from step "
        f"{args.steps // 4:,})"
        if args.end_to_end
        else f"isolated updates at batch {BATCH}, {args.blocks} ABBA blocks of "
        f"{args.per_block} updates, medians"
    )
    command = "python -m benchmarks.perf.batched_seeds " + shown_args(sys.argv[1:])
    section_id = f"batched_seeds_{mode.replace('-', '_')}_{args.threads}t"
    start, end = f"<!-- {section_id}:start -->", f"<!-- {section_id}:end -->"
    cpu = platform.processor() or platform.machine()
    header = (
        f"{start}\n## Batched seeds ({mode}, {args.threads} thread(s))\n\n"
        f"Command: `{command}`. {what}. Machine: {os.cpu_count()} CPUs ({cpu}), load "
        f"average {load[0]:.2f}, {load[1]:.2f}, {load[2]:.2f} at the start; torch "
        f"{torch.__version__}, {args.threads} torch thread(s).{note(args)} Per-seed speedup = "
        "N × single ÷ batched (the issue-15 targets at N = 5: fp32 ≥ 1.5×, bf16 ≥ 2.5×).\n\n"
        "| agent | matmul precision | N seeds | single | batched (all N) | batched ÷ single "
        "| per-seed speedup |"
        + (
            " waste (masked slots) |\n|---|---|---:|---:|---:|---:|---:|---:|\n"
            if args.end_to_end
            else "\n|---|---|---:|---:|---:|---:|---:|\n"
        )
    )
    if args.write:
        update_results(header + "\n".join(rows) + f"\n{end}", start, end)


def shown_args(argv: list[str]) -> str:
    """The command line as a user would type it (arguments with spaces quoted)."""
    return " ".join(f'"{a}"' if " " in a else a for a in argv)


def note(args: argparse.Namespace) -> str:
    return f" {args.note.strip()}" if args.note.strip() else ""


def write_whole_machine(args: argparse.Namespace, load: tuple[float, ...]) -> None:
    n, cores = int(args.seeds.split(",")[0]), os.cpu_count() or 1
    results = whole_machine(n, args.steps, cores)
    sb3 = results[0][1]
    rows = [f"| {name} | {t:.0f} s | {sb3 / t:.2f}× |" for name, t in results]
    print("\n".join(rows))
    command = "python -m benchmarks.perf.batched_seeds " + shown_args(sys.argv[1:])
    start, end = (
        "<!-- batched_seeds_whole_machine:start -->",
        "<!-- batched_seeds_whole_machine:end -->",
    )
    section = (
        f"{start}\n## Batched seeds: the whole machine, {n} TD3 seeds\n\n"
        f"Command: `{command}`. {n} seeds × {args.steps:,} steps of TD3 on "
        f"Walker2d-pybullet-{WHOLE_MACHINE_ENV} (`--reward default`, training from step "
        f"{args.steps // 4:,}, the paper's hyper-parameters; SB3 2.x TD3 with the same), all "
        "processes started at once, one torch thread each unless the way says otherwise, on "
        f"{cores} CPUs; load average {load[0]:.2f} at the start.{note(args)} Wall time until "
        "the last one ended (the issue-15 target: one process per core with seeds batched "
        "≥ 2× sooner than the SB3 processes).\n\n| way | wall time | × SB3 |\n|---|---:|---:|\n"
        + "\n".join(rows)
        + f"\n{end}"
    )
    if args.write:
        update_results(section, start, end)


if __name__ == "__main__":
    main()
