"""``bipedbench submit`` and ``bipedbench leaderboard verify | build``: pack a submission,
check one without trusting it, build the board (:mod:`bipedbench.leaderboard`)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import numpy as np
import typer

from bipedbench.cli.app import app, fail


@app.command()
def submit(
    run_dirs: Annotated[list[Path], typer.Argument(help="Finished runs: one method, its seeds.")],
    output: Annotated[Path, typer.Option("-o", "--output", help="The .zip to write.")] = Path(
        "submission.zip"
    ),
    description: Annotated[str, typer.Option(help="Free-text description of the method.")] = "",
    link: Annotated[str, typer.Option(help="A link (paper, code).")] = "",
    add_to: Annotated[
        Path | None,
        typer.Option(
            help="An existing submission of the same method: the runs' seeds join its seeds "
            "(it is verified first; -o may name it)."
        ),
    ] = None,
) -> None:
    """Pack a leaderboard submission: submission.json, each seed's actor as safetensors, the
    sha256 of every file (see leaderboard/README.md)."""
    from bipedbench.leaderboard.submit import make_submission

    try:
        sub = make_submission(run_dirs, output, description, link, add_to)
    except (ValueError, OSError) as exc:
        raise fail(str(exc)) from None
    best = ", ".join(f"s{s['seed']} {s['best_return']:.1f}" for s in sub["seeds"])
    typer.echo(
        f"wrote {output}: {sub['agent']['name']} + {sub['reward']} on {sub['env']['id']}; "
        f"best {best}"
    )


leaderboard_app = typer.Typer(help="Verify leaderboard submissions.", rich_markup_mode=None)
app.add_typer(leaderboard_app, name="leaderboard")


_BOARD_EPISODES_HELP = (
    "Board episodes per seed and table env (the board's reset seeds; the default is the "
    "board's protocol, fewer only for a quick look)."
)


@leaderboard_app.command("verify")
def leaderboard_verify(
    archive: Annotated[Path, typer.Argument(help="A submission .zip.")],
    episodes: Annotated[int, typer.Option(min=1, help=_BOARD_EPISODES_HELP)] = 100,
    robustness: Annotated[
        bool,
        typer.Option(
            help="Also re-run each claimed robustness grid (slow: the standard suite is 10 "
            "episodes × 31 cells × 2 simulators per seed) and reject a score off by more than "
            "0.02."
        ),
    ] = False,
    time_budget: Annotated[
        float, typer.Option(min=1, help="Seconds one seed's measurement on one env may take.")
    ] = 900.0,
) -> None:
    """Check a submission without trusting it (bounded reads, schema, hashes, tensors), then
    measure every seed on the board's episodes of each table env it is valid for."""
    from bipedbench.leaderboard.verify import verify

    try:
        result = verify(archive, episodes, robustness=robustness, time_budget=time_budget)
    except Exception as exc:  # any archive, however broken: one line
        from bipedbench.leaderboard.build import one_line

        raise fail(f"rejected: {one_line(exc)}") from None
    for table, scores in result.scores.items():
        mark = " (trained here)" if table == result.trained_on else ""
        line = ", ".join(
            f"s{k} {v.mean_return:.1f}"
            + ("" if np.isnan(v.walks_fraction) else f" ({v.walks_fraction:.0%} walk)")
            for k, v in sorted(scores.items())
        )
        typer.echo(f"verified {archive}: {table}{mark}, board return over {episodes} episodes: "
                   f"{line}")  # fmt: skip
    if result.robustness:
        scores = ", ".join(f"s{k} {v:.3f}" for k, v in sorted(result.robustness.items()))
        typer.echo(f"robustness re-run: {scores}")


@leaderboard_app.command("build")
def leaderboard_build(
    submissions: Annotated[Path, typer.Option(help="Directory of submission .zip files.")] = Path(
        "leaderboard/submissions"
    ),
    out: Annotated[Path, typer.Option(help="Output directory.")] = Path("leaderboard/site"),
    episodes: Annotated[int, typer.Option(min=1, help=_BOARD_EPISODES_HELP)] = 100,
    robustness: Annotated[
        bool, typer.Option(help="Also re-run every claimed robustness grid (slow).")
    ] = False,
    cache: Annotated[
        bool,
        typer.Option(
            help="Keep each archive's verdict (accepted or rejected) and the statistics in "
            "OUT/verifications and measure only new archives (or all, after a protocol change); "
            "--no-cache measures every archive anew."
        ),
    ] = True,
) -> None:
    """Verify every submission and write LEADERBOARD.md, index.html and the figures (a bad
    archive is listed as rejected, the rest is built)."""
    from bipedbench.leaderboard.build import build

    try:
        path = build(submissions, out, episodes, robustness, use_cache=cache)
    except (ValueError, OSError) as exc:
        raise fail(str(exc)) from None
    typer.echo(f"wrote {path}, {out / 'index.html'}")
