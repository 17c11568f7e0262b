"""Benchmark: training throughput of bipedbench's agents against Stable-Baselines3 TD3.

Same env (``bipedbench/Walker2d-mujoco-v0``), same protocol (the paper's: 400-300 nets, batch 100,
lr 1e-3, τ 0.005, policy delay 2, target noise 0.2 clipped at 0.5, exploration N(0, 0.1),
at every episode end as many updates as the episode had steps), same number of random and
learning steps. Candidates run in rounds in one process, in ABBA order (so a change in
machine load hits all of them); the fp32 matmul peak is measured at the start and the end of
the run, and ``--write`` refuses a run in which it moved by more than 10 %. Usage::

    python -m benchmarks.perf.train_throughput                  # 2 rounds, 2,000 + 3,000 steps
    python -m benchmarks.perf.train_throughput --threads 1 --write   # also updates RESULTS.md

Rates are taken between the first and the last episode end of the learning phase (complete
episodes, each followed by its updates), the same way for every candidate:

- env-steps/s: end-to-end (acting, simulating, storing, sampling, updating);
- updates/s in training: updates ÷ time inside the training call (sampling included);
- GFLOP/s: useful matmul FLOPs of an update (``isolated_update.update_flops``) × the
  isolated update rate (fixed batch, no sampling), as a fraction of the 1024³ fp32 matmul
  rate measured right after it at the same thread count (so a slower machine moves both
  alike).
"""

from __future__ import annotations

import argparse
import contextlib
import os
import platform
import statistics
import sys
import tempfile
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path

import torch

from benchmarks.lib.isolated_update import update_flops, update_rate
from benchmarks.lib.results_file import update_results
from benchmarks.lib.sb3_protocol import sb3_td3

ENV_ID = "bipedbench/Walker2d-mujoco-v0"
MAX_DRIFT = 0.10
"""--write refuses a run whose matmul speed at the end differs this much from the start."""


@dataclass(frozen=True)
class Candidate:
    """What runs: a bipedbench agent with run options, or SB3's TD3."""

    agent: str
    """bipedbench agent name, or ``sb3_td3``."""
    flush_denormal: bool = True
    """bipedbench's default; SB3 as shipped leaves denormals on (False)."""
    matmul_precision: str = "highest"
    """bipedbench's ``--matmul-precision`` (SB3: always highest)."""
    threads: int | str | None = None
    """bipedbench's ``--threads`` (``auto``: the tuner); None: the benchmark's ``--threads``."""


CANDIDATES = {
    "td3": Candidate("td3"),
    "atd3": Candidate("atd3"),
    "atd3_rnn": Candidate("atd3_rnn"),
    "sb3_td3": Candidate("sb3_td3", flush_denormal=False),
    # Optional (--candidates): what one setting is worth, and SB3 given the same flag.
    "td3/no-ftz": Candidate("td3", flush_denormal=False),
    "sb3_td3/ftz": Candidate("sb3_td3", flush_denormal=True),
    "td3/bf16": Candidate("td3", matmul_precision="medium"),
    "atd3/bf16": Candidate("atd3", matmul_precision="medium"),
    "atd3_rnn/bf16": Candidate("atd3_rnn", matmul_precision="medium"),
    "td3/auto": Candidate("td3", threads="auto"),
    "atd3/auto": Candidate("atd3", threads="auto"),
    "atd3_rnn/auto": Candidate("atd3_rnn", threads="auto"),
}
DEFAULT_CANDIDATES = ("td3", "atd3", "atd3_rnn", "sb3_td3")


@dataclass
class Measure:
    """Episode-end records ``(time, env steps, updates)`` and time spent in training."""

    records: list[tuple[float, int, int]] = field(default_factory=list)
    train_time: float = 0.0
    train_updates: int = 0
    threads: list[str] = field(default_factory=list)
    """Thread count at each learning episode's end (bipedbench runs)."""
    tuner: dict[int, float] | None = None
    """``--threads auto``: the last probe's median seconds per update of each count."""
    probes: int = 0
    """``--threads auto``: how many probes the tuner ran."""

    def rates(self, start_steps: int) -> tuple[float, float]:
        """(env-steps/s, updates/s) between the first and last learning-phase episode end."""
        learn = [r for r in self.records if r[1] > start_steps and r[2] > 0]
        if len(learn) < 2:
            raise RuntimeError("fewer than two learning episodes: raise --learn-steps")
        (t0, s0, u0), (t1, s1, u1) = learn[0], learn[-1]
        return (s1 - s0) / (t1 - t0), (u1 - u0) / (t1 - t0)


def run_bipedbench(c: Candidate, start: int, learn: int, seed: int) -> Measure:
    """One bipedbench training run through the real Trainer (evaluation/checkpoints off)."""
    from bipedbench.training.config import EnvConfig, RunConfig, TrainConfig
    from bipedbench.training.loop import Trainer

    config = RunConfig(
        agent=c.agent,
        train=TrainConfig(steps=start + learn, start_steps=start, eval_every=10**9, seed=seed),
        env=EnvConfig(None, None, ENV_ID),
        device="cpu",
        matmul_precision=c.matmul_precision,
        flush_denormal=c.flush_denormal,
    )
    threads = torch.get_num_threads()
    trainer = Trainer(config, c.threads)
    m = Measure()
    trainer._evaluate = lambda: None  # type: ignore[method-assign]
    trainer._save_checkpoint = lambda: None  # type: ignore[method-assign]
    train, end_episode = trainer._train, trainer._end_episode

    def timed_train(updates: int) -> dict[str, float]:
        t = time.perf_counter()
        out = train(updates)
        if trainer.state.step > start:
            m.train_time += time.perf_counter() - t
            m.train_updates += updates
        return out

    def recorded_end(*args: object) -> None:
        end_episode(*args)  # type: ignore[arg-type]
        m.records.append((time.perf_counter(), trainer.state.step, trainer.agent.updates))

    trainer._train = timed_train  # type: ignore[method-assign]
    trainer._end_episode = recorded_end  # type: ignore[method-assign]
    with tempfile.TemporaryDirectory() as tmp:
        trainer.start(Path(tmp) / "run")
        trainer.run(progress=False)
        rows = trainer.train_log.rows()
    m.threads = [row["threads"] for row in rows if int(row["updates"]) > 0]
    if trainer.tuner is not None:
        m.tuner, m.probes = dict(trainer.tuner.timings), trainer.tuner.probes
    torch.set_num_threads(threads)  # the tuner may have changed it
    return m


def run_sb3(c: Candidate, start: int, learn: int, seed: int) -> Measure:
    """Stable-Baselines3 TD3 with bipedbench's protocol."""
    import gymnasium as gym

    import bipedbench  # noqa: F401  (registers the env)

    # A bipedbench run earlier in this process set both process-wide: undo for SB3 as shipped.
    torch.set_flush_denormal(c.flush_denormal)
    torch.set_float32_matmul_precision("highest")

    env = gym.make(ENV_ID)
    model = sb3_td3(env, seed, start)
    m = Measure()
    train = model.train

    def recorded_train(gradient_steps: int, batch_size: int = 100) -> None:
        t = time.perf_counter()
        train(gradient_steps, batch_size)
        done = time.perf_counter()
        m.train_time += done - t
        m.train_updates += gradient_steps
        m.records.append((done, model.num_timesteps, model._n_updates))

    model.train = recorded_train  # type: ignore[method-assign]
    model.learn(total_timesteps=start + learn)
    env.close()
    return m


@contextlib.contextmanager
def torch_settings(threads: int, matmul_precision: str) -> Iterator[None]:
    """Torch's thread count and fp32 matmul precision inside the block, restored after it."""
    before = torch.get_num_threads(), torch.get_float32_matmul_precision()
    torch.set_num_threads(threads)
    torch.set_float32_matmul_precision(matmul_precision)
    try:
        yield
    finally:
        torch.set_num_threads(before[0])
        torch.set_float32_matmul_precision(before[1])


def isolated_update_rate(c: Candidate, seconds: float, threads: int) -> float:
    """Updates/s of a bipedbench agent on one fixed random batch of 100 (no sampling), with
    the candidate's compute settings (as its Trainer sets them) at ``threads`` threads."""
    torch.set_flush_denormal(c.flush_denormal)
    with torch_settings(threads, c.matmul_precision):
        return update_rate(c.agent, seconds)


def peak_at(threads: int) -> float:
    """The 1024³ fp32 matmul rate at ``threads`` threads (fp32: highest precision)."""
    with torch_settings(threads, "highest"):
        return matmul_gflops(1024, 1024, 1024, seconds=0.5)


def matmul_gflops(m: int, k: int, n: int, seconds: float = 1.0) -> float:
    """Best-of-5 fp32 GFLOP/s of ``(m×k) @ (k×n)``."""
    a, b = torch.randn(m, k), torch.randn(k, n)
    out = torch.empty(m, n)
    for _ in range(3):
        torch.mm(a, b, out=out)
    best = 0.0
    for _ in range(5):
        reps, t0 = 0, time.perf_counter()
        while time.perf_counter() - t0 < seconds / 5:
            torch.mm(a, b, out=out)
            reps += 1
        best = max(best, 2.0 * m * k * n * reps / (time.perf_counter() - t0) / 1e9)
    return best


def cpu_model() -> str:
    """The CPU's model name and the number of CPUs."""
    model = platform.processor() or platform.machine()
    with open("/proc/cpuinfo") as f:
        for line in f:
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    return f"{model}, {os.cpu_count()} CPUs"


def machine() -> str:
    """CPU model, core count, load, versions."""
    import stable_baselines3

    load = ", ".join(f"{x:.2f}" for x in os.getloadavg())
    return (
        f"{cpu_model()}, load average {load} at the start; Python "
        f"{platform.python_version()}, torch {torch.__version__}, stable-baselines3 "
        f"{stable_baselines3.__version__}, {torch.get_num_threads()} torch threads"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--threads", type=int, default=None, help="torch.set_num_threads")
    parser.add_argument("--rounds", type=int, default=2)
    parser.add_argument("--start-steps", type=int, default=2_000)
    parser.add_argument("--learn-steps", type=int, default=3_000)
    parser.add_argument("--update-seconds", type=float, default=3.0)
    parser.add_argument(
        "--candidates",
        default=",".join(DEFAULT_CANDIDATES),
        help=f"comma-separated, from {', '.join(CANDIDATES)}",
    )
    parser.add_argument("--write", action="store_true", help="replace the RESULTS.md section")
    parser.add_argument(
        "--allow-drift",
        action="store_true",
        help="write even if the matmul speed changed by more than "
        f"{MAX_DRIFT * 100:.0f}%% in the run",
    )
    parser.add_argument(
        "--section", default="train_throughput", help="RESULTS.md section name (markers)"
    )
    args = parser.parse_args()
    if args.threads:
        torch.set_num_threads(args.threads)
    candidates = args.candidates.split(",")
    unknown = [c for c in candidates if c not in CANDIDATES]
    if unknown:
        parser.error(f"unknown candidates {unknown}; known: {', '.join(CANDIDATES)}")
    info = machine()
    print(info, flush=True)
    peak = matmul_gflops(1024, 1024, 1024)
    small = matmul_gflops(100, 400, 1200)
    print(f"fp32 matmul: {peak:.0f} GFLOP/s (1024³), {small:.0f} (100×400 @ 400×1200)")

    env_rate: dict[str, list[float]] = {c: [] for c in candidates}
    upd_rate: dict[str, list[float]] = {c: [] for c in candidates}
    train_rate: dict[str, list[float]] = {c: [] for c in candidates}
    iso_rate: dict[str, list[float]] = {
        c: [] for c in candidates if CANDIDATES[c].agent != "sb3_td3"
    }
    local_peak: dict[str, list[float]] = {c: [] for c in candidates}
    """The 1024³ matmul rate right after each measurement, at the same thread count."""
    runners: dict[str, Callable[[int], Measure]] = {
        c: (
            lambda seed, c=CANDIDATES[c]: (run_sb3 if c.agent == "sb3_td3" else run_bipedbench)(
                c, args.start_steps, args.learn_steps, seed
            )
        )
        for c in candidates
    }
    for r in range(args.rounds):
        # ABBA order: a steady drift in machine speed then hits every candidate alike.
        for c in candidates if r % 2 == 0 else candidates[::-1]:
            m = runners[c](r)
            steps, updates = m.rates(args.start_steps)
            env_rate[c].append(steps)
            upd_rate[c].append(updates)
            train_rate[c].append(m.train_updates / m.train_time)
            line = f"round {r} {c}: {steps:.1f} env-steps/s, {updates:.1f} updates/s"
            if CANDIDATES[c].threads == "auto":
                counts = {t: m.threads.count(t) for t in sorted(set(m.threads))}
                probe = ", ".join(f"{t}: {1e3 * sec:.2f} ms" for t, sec in (m.tuner or {}).items())
                line += f", threads at episode ends {counts}, {m.probes} probe(s), last {probe}"
            # an auto candidate: at the count its tuner chose last
            threads = int(m.threads[-1]) if m.threads else torch.get_num_threads()
            if c in iso_rate:
                iso_rate[c].append(
                    isolated_update_rate(CANDIDATES[c], args.update_seconds, threads)
                )
                line += f", isolated update {iso_rate[c][-1]:.1f}/s"
            local_peak[c].append(peak_at(threads))
            line += f", matmul {local_peak[c][-1]:.0f} GFLOP/s"
            print(line + f", load {os.getloadavg()[0]:.2f}", flush=True)
    torch.set_float32_matmul_precision("highest")
    peak_end = matmul_gflops(1024, 1024, 1024)
    print(f"fp32 matmul at the end: {peak_end:.0f} GFLOP/s")
    drift = abs(peak_end - peak) / max(peak, peak_end)
    peak = max(peak, peak_end)  # the best the machine showed in this run

    med = statistics.median
    sb3 = env_rate.get("sb3_td3")
    rows = [
        "| agent | env-steps/s | × SB3 (each round) | updates/s (end-to-end) "
        "| updates/s in training | isolated update/s | GFLOP/update | GFLOP/s | % of peak |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for c in candidates:
        flops = update_flops(CANDIDATES[c].agent)
        rates = iso_rate[c] if c in iso_rate else train_rate[c]
        gflops = flops * med(rates) / 1e9
        # each round's rate against the matmul speed measured right after it
        share = med([flops * r / 1e9 / p for r, p in zip(rates, local_peak[c], strict=True)])
        iso = f"{med(iso_rate[c]):.1f}" if c in iso_rate else "— (in training)"
        ratio = "—"
        if sb3 is not None:  # ratios within a round, then their median
            ratios = [a / b for a, b in zip(env_rate[c], sb3, strict=True)]
            ratio = f"{med(ratios):.2f}× ({', '.join(f'{x:.2f}' for x in ratios)})"
        rows.append(
            f"| {c} | {med(env_rate[c]):.1f} | {ratio} "
            f"| {med(upd_rate[c]):.1f} | {med(train_rate[c]):.1f} | {iso} | {flops / 1e9:.3f} "
            f"| {gflops:.1f} | {100 * share:.0f} % |"
        )
    table = "\n".join(rows)
    print(table)
    if args.write and drift > MAX_DRIFT and not args.allow_drift:
        print(
            f"RESULTS.md not written: the matmul speed changed by {100 * drift:.0f} % between "
            "the start and the end (another load on the machine); rerun when it is idle, or "
            "pass --allow-drift"
        )
    elif args.write:
        mark_start, mark_end = f"<!-- {args.section}:start -->", f"<!-- {args.section}:end -->"
        command = "python -m benchmarks.perf.train_throughput " + " ".join(sys.argv[1:])
        section = "\n".join(
            [
                mark_start,
                f"## Training throughput, {torch.get_num_threads()} thread(s)",
                "",
                f"Command: `{command.strip()}`. Machine: {info}.",
                f"fp32 matmul in this run: {peak:.0f} GFLOP/s (1024³, the better of the "
                f"start and the end ({peak_end:.0f})), {small:.0f} GFLOP/s for 100×400 @ "
                f"400×1200. Medians of {args.rounds} rounds in ABBA order, {args.start_steps} "
                f"random + {args.learn_steps} learning steps each; × SB3 is the median of the "
                "ratios within each round (listed). SB3's GFLOP/s uses its "
                "updates/s in training (sampling included), the others their isolated update "
                "rate. `/no-ftz`: denormals not flushed; `/ftz`: SB3 with bipedbench's "
                "flush-to-zero setting; `/bf16`: `--matmul-precision medium` (bf16 "
                "multiplies, fp32 accumulation; % of the fp32 peak). % of peak: each round's "
                "GFLOP/s over the 1024³ fp32 matmul rate measured right after it at the same "
                "thread count, median over rounds.",
                "",
                table,
                mark_end,
            ]
        )
        update_results(section, mark_start, mark_end)


if __name__ == "__main__":
    main()
