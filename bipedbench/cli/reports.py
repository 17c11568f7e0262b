"""``bipedbench report``, ``reproduce paper`` and ``sweep``: tables of runs, and run sets
executed resumably. The work is the library's
(:func:`~bipedbench.experiments.run_analysis.report_runs`,
:func:`~bipedbench.experiments.reproduce.reproduce_paper`,
:func:`~bipedbench.experiments.reproduce.run_sweep`)."""

from __future__ import annotations

import dataclasses
import shlex
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import typer

from bipedbench.cli.app import BackendName, RobotName, app, fail
from bipedbench.cli.train import run_flag_overrides
from bipedbench.training.config import parse_seeds

if TYPE_CHECKING:
    from bipedbench.experiments.reproduce import Execution


@app.command()
def report(
    run_dirs: Annotated[list[Path], typer.Argument(help="Run directories (any methods, seeds).")],
    out: Annotated[Path, typer.Option(help="Output directory.")] = Path("report"),
    similarity: Annotated[
        bool, typer.Option(help="Also analyze every run's best policy (gait similarity).")
    ] = False,
    episodes: Annotated[int, typer.Option(min=1, help="Episodes per run for --similarity.")] = 10,
    board_episodes: Annotated[
        int,
        typer.Option(
            min=0,
            help="Also measure each run's best policy on the leaderboard's fixed episodes "
            "(100: the board's protocol; cached in RUN/board_return.json) and add the board-"
            "return table; 0: off.",
        ),
    ] = 0,
) -> None:
    """Reward table (the paper's statistic, IQM + 95 % CI, walking seeds), learning curves
    and optionally gait similarity and the board return, as report.md + PNGs."""
    from bipedbench.experiments.run_analysis import report_runs

    try:
        path = report_runs(run_dirs, out, similarity, episodes, board_episodes)
    except (ValueError, OSError) as exc:
        raise fail(str(exc)) from None
    typer.echo(f"wrote {path} and {out / 'learning_curves.png'}")


reproduce_app = typer.Typer(
    help="Reproduce a paper's experiments with the suite.", rich_markup_mode=None
)
app.add_typer(reproduce_app, name="reproduce")


_BATCH_SEEDS_HELP = (
    "on: the seeds of one configuration share a process (`bipedbench run --seeds`, split "
    "over --jobs processes); off: a process per seed; auto (default): on with CUDA, off on "
    "a CPU, where batched seeds measured no faster (benchmarks/RESULTS.md)."
)


_EXECUTOR_HELP = (
    "local: subprocesses on this machine, --jobs at a time; ray: one Ray task per run (or "
    "batch of seeds), retried if its worker dies; a local cluster of --jobs CPUs unless "
    "--ray-address (pip install 'bipedbench[ray]'; docs/training.md)."
)


# The executor options `reproduce paper` and `sweep` share.
_Executor = Annotated[str, typer.Option(help=_EXECUTOR_HELP)]
_BatchSeeds = Annotated[str, typer.Option(help=_BATCH_SEEDS_HELP)]
_RayAddress = Annotated[
    str | None, typer.Option(help="--executor ray: a running cluster's address.")
]
_RayCpus = Annotated[float, typer.Option(help="--executor ray: CPUs per task.")]
_RayGpus = Annotated[float, typer.Option(help="--executor ray: GPUs per task.")]


def _execution(options: dict[str, Any]) -> Execution:
    """The run set's :class:`Execution` from a command's options (``locals()``), which carry
    its field names: the one place that maps the six executor options."""
    from bipedbench.experiments.reproduce import Execution

    return Execution(**{field.name: options[field.name] for field in dataclasses.fields(Execution)})


@reproduce_app.command("paper")
def reproduce_paper(
    robot: Annotated[
        RobotName,
        typer.Option(
            help="Robot (Atlas' table runs on Atlas-v2, the paper's robot; "
            '--run-args "--env-version v0" for round 4\'s PD Atlas).'
        ),
    ] = "walker2d",
    backend: Annotated[
        BackendName | None,
        typer.Option(
            help="Simulator (default: the robot's table's, pybullet for both; "
            "why: bipedbench/experiments/reproduce.py)."
        ),
    ] = None,
    seeds: Annotated[
        str, typer.Option(help="Number of seeds (5: seeds 0-4), or a list/range: 0,3,7 or 0-4.")
    ] = "5",
    steps: Annotated[
        int | None, typer.Option(help="Steps per run (default: the paper's, 300k / 1M).")
    ] = None,
    methods: Annotated[
        str | None,
        typer.Option(help="Comma-separated subset of td3_rd, td3_gait, atd3_gait, atd3_rnn_gait."),
    ] = None,
    out: Annotated[Path, typer.Option(help="Root directory of the runs.")] = Path("runs/paper"),
    jobs: Annotated[int, typer.Option(help="Runs at a time (one torch thread each).")] = 0,
    executor: _Executor = "local",
    batch_seeds: _BatchSeeds = "auto",
    ray_address: _RayAddress = None,
    ray_cpus: _RayCpus = 1.0,
    ray_gpus: _RayGpus = 0.0,
    run_args: Annotated[
        str, typer.Option(help="Extra `bipedbench run` flags for every new run, e.g. for tests.")
    ] = "",
    similarity_episodes: Annotated[
        int, typer.Option(min=1, help="Episodes per run for the gait-similarity table.")
    ] = 10,
    q_error: Annotated[
        bool,
        typer.Option(
            help="Also the paper's Q-value-error runs (ATD3, ATD3_RNN on r^d − 0.5; methods "
            "atd3_rd, atd3_rnn_rd) and --q-error on every r^d − 0.5 run."
        ),
    ] = False,
) -> None:
    """Run the paper's table (TD3 + r^d, TD3/ATD3/ATD3_RNN + r^d + r̂^g) at its budget, resumably
    (finished runs are skipped, killed ones resumed), then write ROOT/report/report.md."""
    from bipedbench.experiments.reproduce import reproduce_paper

    try:
        path = reproduce_paper(
            out,
            robot,
            backend,
            parse_seeds(seeds),
            methods.split(",") if methods else None,
            steps,
            run_flag_overrides(shlex.split(run_args)),
            q_error,
            _execution(locals()),
            similarity_episodes,
            typer.echo,
        )
    except (ValueError, OSError) as exc:
        raise fail(str(exc)) from None
    typer.echo(f"wrote {path} and {path.parent / 'learning_curves.png'}")


@app.command()
def sweep(
    agents: Annotated[str, typer.Option(help="Comma-separated agents.")] = "td3",
    rewards: Annotated[str, typer.Option(help="Comma-separated reward specs.")] = "paper",
    backends: Annotated[str, typer.Option(help="Comma-separated backends.")] = "pybullet",
    robots: Annotated[str, typer.Option(help="Comma-separated robots.")] = "walker2d",
    seeds: Annotated[str, typer.Option(help="N (0…N−1), a list 0,3,7 or a range 0-4.")] = "3",
    grid: Annotated[
        Path | None,
        typer.Option(
            help="A TOML file with a [grid] table (agents, rewards, backends, robots, "
            "seeds as lists) instead of the flags."
        ),
    ] = None,
    steps: Annotated[int | None, typer.Option(help="Steps per run (default: the paper's).")] = None,
    out: Annotated[Path, typer.Option(help="Root directory of the runs.")] = Path("runs/sweep"),
    jobs: Annotated[int, typer.Option(help="Runs at a time (one torch thread each).")] = 0,
    executor: _Executor = "local",
    batch_seeds: _BatchSeeds = "auto",
    ray_address: _RayAddress = None,
    ray_cpus: _RayCpus = 1.0,
    ray_gpus: _RayGpus = 0.0,
    run_args: Annotated[str, typer.Option(help="Extra `bipedbench run` flags for new runs.")] = "",
) -> None:
    """Run a grid (agents × rewards × backends × robots × seeds) as ROOT/<config>/s<seed> run
    directories, resumably (finished runs skipped, killed ones resumed), then write
    ROOT/report/report.md."""
    from bipedbench.experiments.reproduce import load_grid, run_sweep

    def split(text: str) -> list[str]:
        return [t.strip() for t in text.split(",") if t.strip()]

    try:
        axes: dict[str, Any] = {"agents": split(agents), "rewards": split(rewards),
                                "backends": split(backends), "robots": split(robots)}  # fmt: skip
        seed_list = parse_seeds(seeds)
        if grid is not None:
            from_file, file_seeds = load_grid(grid)
            axes |= from_file
            seed_list = file_seeds if file_seeds is not None else seed_list
        path = run_sweep(
            out,
            axes,
            seed_list,
            steps,
            run_flag_overrides(shlex.split(run_args)),
            _execution(locals()),
            typer.echo,
        )
    except (ValueError, OSError) as exc:
        raise fail(str(exc)) from None
    typer.echo(f"wrote {path} and {path.parent / 'learning_curves.png'}")
