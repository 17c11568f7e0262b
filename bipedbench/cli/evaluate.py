"""``bipedbench eval``, ``analyze``, ``robustness`` and ``rollout``: a trained policy
re-scored, compared with human gait, perturbed, or recorded. The work is the library's
(:func:`~bipedbench.training.evaluation.evaluate_run`,
:func:`~bipedbench.experiments.run_analysis.analyze_run`,
:func:`~bipedbench.experiments.robustness.robustness_of_run`,
:func:`~bipedbench.experiments.recording.record_rollouts`)."""

from __future__ import annotations

import contextlib
import json
from collections.abc import Iterator
from pathlib import Path
from typing import Annotated, Any

import typer
from rich.table import Table

from bipedbench.cli.app import BackendName, RobotName, app, console, fail, set_threads


@app.command("eval")
def eval_(
    run_dir: Annotated[Path, typer.Argument(help="A run directory written by `bipedbench run`.")],
    backend: Annotated[
        BackendName | None,
        typer.Option(help="Evaluate on this simulator instead (default: the run's)."),
    ] = None,
    robot: Annotated[RobotName | None, typer.Option(help="Robot (default: the run's).")] = None,
    env: Annotated[str | None, typer.Option(help="A Gymnasium id instead.")] = None,
    episodes: Annotated[int, typer.Option(help="Evaluation episodes.")] = 10,
    policy: Annotated[str, typer.Option(help="best (best_policy.pt) or last (checkpoint).")] = (
        "best"
    ),
    seed: Annotated[int | None, typer.Option(min=0, help="Seed (default: the run's).")] = None,
    device: Annotated[str, typer.Option(help="auto, cpu, cuda[:N].")] = "auto",
    as_json: Annotated[bool, typer.Option("--json", help="Print the result as JSON.")] = False,
    threads: Annotated[int | None, typer.Option(help="Torch CPU threads.")] = 1,
) -> None:
    """Re-evaluate a saved policy (deterministic, test reward r^d), e.g. on the other backend."""
    from bipedbench.training.evaluation import evaluate_run

    try:
        set_threads(threads)
        summary, result, notes = evaluate_run(
            run_dir, backend, robot, env, episodes, policy, seed, device
        )
    except (ValueError, OSError) as exc:
        raise fail(str(exc)) from None
    for note in notes:
        typer.echo(note, err=True)
    if as_json:
        typer.echo(json.dumps(summary))
        return
    typer.echo(
        f"{summary['env']}: {policy} policy (step {summary['policy_step']}), {episodes} "
        f"episodes: return {result.mean_return:.2f} ± {result.std_return:.2f}, "
        f"length {result.mean_length:.1f}" + (f", {result.walks_text()}" if result.verdicts else "")
    )


@app.command()
def analyze(
    run_dir: Annotated[Path, typer.Argument(help="A run directory written by `bipedbench run`.")],
    episodes: Annotated[int, typer.Option(min=1, help="Deterministic test episodes.")] = 10,
    policy: Annotated[str, typer.Option(help="best (best_policy.pt) or last (checkpoint).")] = (
        "best"
    ),
    reference: Annotated[
        Path | None,
        typer.Option(help="Human gait CSV (default: the packaged Schwartz 2008 reference)."),
    ] = None,
    speed: Annotated[str, typer.Option(help="Speed band of the reference.")] = "Free",
    seed: Annotated[int, typer.Option(min=0, help="Episode i resets with seed + i.")] = 0,
    out: Annotated[
        Path | None, typer.Option(help="Output directory (default: RUN_DIR/analysis).")
    ] = None,
    measure: Annotated[
        str,
        typer.Option(
            help="suite: the paper's text as the suite reads it (the default); authors: as "
            "the authors' analysis code computes it (bipedbench.analysis.authors_similarity). "
            "Both are computed and written; this picks the table shown."
        ),
    ] = "suite",
) -> None:
    """Gait similarity to humans of a run's policy (the paper's cosine, DTW, Fréchet,
    cadence, step length, speed); writes gait_similarity.json and gait_curves.png."""
    from bipedbench.experiments.run_analysis import analyze_run

    if measure not in ("suite", "authors"):
        raise fail(f"--measure must be suite or authors, got {measure!r}")
    try:
        data, result, png = analyze_run(run_dir, episodes, policy, reference, speed, seed, out)
    except (OSError, RuntimeError, ValueError) as exc:
        raise fail(str(exc)) from None
    target = out or run_dir / "analysis"
    authors = data["authors"]
    if measure == "authors":
        table = Table("joint", "cosine (authors' measure)")
        for name, cosine in authors["joints"].items():
            table.add_row(name, f"{cosine:.3f}")
    else:
        table = Table("joint", "cosine", "DTW (deg)", "Fréchet (deg)", "in human ±SD band")
        for name, j in result.joints.items():
            table.add_row(name, f"{j.cosine:.3f}", f"{j.dtw_deg:.1f}", f"{j.frechet_deg:.1f}",
                          f"{j.in_band:.0%}")  # fmt: skip
    console.print(table)
    console.print(
        f"similarity (mean cosine) {result.score:.3f} (the suite's measure), "
        f"{authors['score']:.3f} (the authors'), over {result.gaits[0]} right / "
        f"{result.gaits[1]} left gaits; cadence {result.cadence:.1f} steps/min, step length "
        f"{result.step_length:.2f} m, speed {result.speed:.2f} m/s\nwrote "
        f"{target / 'gait_similarity.json'} and {png}",
        highlight=False,
    )


@app.command()
def robustness(
    run_dir: Annotated[Path, typer.Argument(help="A run directory written by `bipedbench run`.")],
    suite: Annotated[
        str,
        typer.Option(
            help="standard (= standard-v2), standard-v1, or a TOML file with a [perturbations] "
            "table (bipedbench/experiments/robustness.py: SUITES)."
        ),
    ] = "standard",
    backends: Annotated[
        str | None, typer.Option(help="Comma-separated (default: the run's, then the other).")
    ] = None,
    episodes: Annotated[int, typer.Option(min=1, help="Deterministic episodes per cell.")] = 10,
    seed: Annotated[int | None, typer.Option(min=0, help="Seed (default: the run's).")] = None,
    out: Annotated[
        Path | None, typer.Option(help="Output directory (default: RUN_DIR/robustness).")
    ] = None,
    progress: Annotated[bool, typer.Option(help="Show a progress bar.")] = True,
) -> None:
    """The run's best policy under a grid of perturbations on both simulators: robustness.csv,
    robustness.md, robustness.png and the robustness score (bipedbench/experiments/robustness.py). A
    killed suite resumes where it stopped when run again with the same arguments."""
    from bipedbench.experiments.robustness import robustness_of_run

    try:
        with _cell_progress(progress) as (on_start, on_cell):
            table = robustness_of_run(run_dir, suite, backends.split(",") if backends else None,
                                      episodes, seed, out, on_start, on_cell)  # fmt: skip
    except (ValueError, OSError) as exc:
        raise fail(str(exc)) from None
    typer.echo(table.read_text())
    typer.echo(f"wrote {table.parent}/robustness.csv, .json, .md, .png")


@contextlib.contextmanager
def _cell_progress(enabled: bool) -> Iterator[tuple[Any, Any]]:
    """Yields ``(on_start, on_cell)`` for
    :func:`bipedbench.experiments.robustness.run_suite`: a rich bar over the suite's cells
    with the time left, or a line per resumed suite without a bar."""
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        TextColumn,
        TimeElapsedColumn,
        TimeRemainingColumn,
    )

    bar = Progress(
        TextColumn("robustness"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(),
        TextColumn("ETA"), TimeRemainingColumn(), TextColumn("{task.fields[cell]}"),
        disable=not enabled,
    )  # fmt: skip
    task: list[Any] = []

    def on_start(total: int, reused: int) -> None:
        if reused:
            typer.echo(f"resuming: {reused} of {total} cells already measured")
        task.append(bar.add_task("cells", total=total, completed=reused, cell=""))

    def on_cell(cell: Any) -> None:
        level = "" if cell.level is None else f" {cell.level:g}"
        bar.update(task[0], advance=1, cell=f"{cell.backend} {cell.perturbation}{level}: "
                   f"{cell.mean_return:.1f}")  # fmt: skip

    with bar:
        yield on_start, on_cell


@app.command()
def rollout(
    run_dir_or_checkpoint: str | None = typer.Argument(
        None, help="A training run directory or checkpoint (else use --policy)."
    ),
    backend: Annotated[
        BackendName | None,
        typer.Option(help="Simulator backend (default: the run's, else mujoco)."),
    ] = None,
    robot: Annotated[
        RobotName | None, typer.Option(help="Robot name (default: the run's, else walker2d).")
    ] = None,
    episodes: int = typer.Option(1, min=1, help="Episodes, one rerun recording each."),
    rrd: str = typer.Option("rollout.rrd", help="Output .rrd file."),
    seed: int = typer.Option(0, help="Episode i resets with seed + i."),
    policy: str | None = typer.Option(
        None, help="Built-in policy: random, zero or hold (default: random)."
    ),
    max_steps: int | None = typer.Option(None, min=1, help="Stop episodes after this many steps."),
    png: str | None = typer.Option(
        None, help="Also draw the first episode (poses, joint angles, contacts) to this PNG."
    ),
    spawn: bool = typer.Option(False, help="Open the .rrd in the rerun viewer."),
    video: str | None = typer.Option(
        None,
        help="Also film the first episode (the env's rgb_array side view) to this .gif (or "
        ".mp4 with imageio-ffmpeg), at real speed.",
    ),
    video_shrink: int = typer.Option(
        1, min=1, help="--video: keep every n-th pixel (2: 320 × 240, a quarter the size)."
    ),
) -> None:
    """Run a policy deterministically and log its rollouts to a rerun .rrd file (and, with
    --video, film the first episode)."""
    from bipedbench.experiments.recording import RolloutInputError, record_rollouts
    from bipedbench.rollouts.rerun_log import spawn_viewer

    try:
        done = record_rollouts(run_dir_or_checkpoint, backend, robot, episodes, rrd, seed,
                               policy, max_steps, png, video, video_shrink)  # fmt: skip
    except RolloutInputError as exc:
        raise fail(str(exc), 2) from None
    except (OSError, RuntimeError, ValueError) as exc:
        raise fail(str(exc), 1) from None
    for note in done.notes:
        typer.echo(note)
    for ep in done.episodes:
        end = "terminated" if ep.terminated else "truncated"
        console.print(
            f"episode {ep.index} (seed {ep.seed}): {ep.n_steps} steps, {end}, "
            f"return {ep.total_return:.2f}",
            highlight=False,
        )
    console.print(f"wrote {' and '.join(done.written)}", highlight=False)
    if spawn:
        try:
            console.print(spawn_viewer(rrd), highlight=False)
        except RuntimeError as e:
            raise fail(str(e), code=1) from None
