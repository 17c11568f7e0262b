"""``bipedbench robustness``: a trained policy under perturbations, on both simulators.

A **suite** is a grid: perturbation → levels (a named, versioned suite of :data:`SUITES`,
or a TOML file with one ``name = [levels]`` line per perturbation under ``[perturbations]``,
names as in :class:`bipedbench.envs.perturbations.Perturbation`, plus ``push`` for an impulse in
N s at :data:`PUSH_STEP`). Every cell — (backend, perturbation, level), and the unperturbed cell of
each backend — is evaluated exactly like ``bipedbench eval``: the run's best policy, ``episodes``
deterministic episodes of Σ r^d with the suite's fixed evaluation seeds, so the unperturbed cell
on the training backend reproduces ``bipedbench eval`` exactly.

**Retained return** of a cell: its mean return divided by the unperturbed mean return *on the
same backend* (the table), and divided by the unperturbed return *on the training backend*
(the score's). **Robustness score**: the mean over every cell of both backends, the other
backend's unperturbed cell included, of the latter clipped to [0, 1] — 1 for a policy that
keeps its return under every perturbation and on the other simulator, 0 for one that loses
it everywhere.
"""

from __future__ import annotations

import csv
import dataclasses
import json
import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from bipedbench.envs.perturbations import Perturbation

if TYPE_CHECKING:
    from bipedbench.agents.common import Agent
    from bipedbench.training.config import EnvConfig

PUSH_STEP = 200
"""Control step of the push in the ``push`` perturbation (3.3 s into a Walker2d episode)."""

_STANDARD_V1: dict[str, list[float]] = {
    "mass_scale": [0.8, 0.9, 1.1, 1.2],
    "torso_mass_scale": [0.5, 1.5, 2.0],
    "friction_scale": [0.25, 0.5, 1.5],
    "motor_scale": [0.6, 0.8, 1.2],
    "slope_deg": [-5.0, -2.5, 2.5, 5.0],
    "push": [-60.0, -30.0, 30.0, 60.0],
    "obs_noise": [0.01, 0.05, 0.1],
    "action_noise": [0.05, 0.1, 0.2],
    "action_latency": [1, 2, 3],
}

SUITES: dict[str, dict[str, list[float]]] = {
    # ±30 and ±60 N s pushes: at the envs' 4.1 ms physics step the spinning torso turns part of
    # such a push into vertical momentum (benchmarks/experiments/push_momentum.py), so these
    # cells measure a violent shove as each simulator integrates it, not a known impulse.
    "standard-v1": _STANDARD_V1,
    # Pushes of ±5 and ±10 N s, which both simulators deliver within 2 % along x.
    "standard-v2": {**_STANDARD_V1, "push": [-10.0, -5.0, 5.0, 10.0]},
}
"""The named suites: each perturbation at 3–4 levels around none (31 cells per simulator).
A name's grid never changes; a new grid gets a new version."""

SUITE_ALIASES = {"standard": "standard-v2"}
"""Unversioned names and the suite they stand for (outputs record the versioned name)."""

STANDARD = SUITES[SUITE_ALIASES["standard"]]
"""The latest standard suite."""


def suite_name(suite: str | Path) -> str:
    """The versioned name of a named suite (``standard`` → ``standard-v2``), else ``suite``."""
    return SUITE_ALIASES.get(str(suite), str(suite))


def grid_name(grid: dict[str, list[float]]) -> str:
    """The named suite whose grid is ``grid`` (levels compared as numbers), else ``custom``."""

    def as_floats(g: dict[str, list[float]]) -> dict[str, list[float]]:
        return {k: [float(x) for x in v] for k, v in g.items()}

    wanted = as_floats(grid)
    return next((name for name, known in SUITES.items() if as_floats(known) == wanted), "custom")


def suite_of(result: dict[str, Any]) -> str:
    """The suite a robustness result or claim was measured on: named from its grid
    (``custom`` if no named suite has it); one without its grid keeps the name it gives."""
    if isinstance(result.get("grid"), dict):
        return grid_name(result["grid"])
    return suite_name(result.get("suite") or "unknown suite")


def load_suite(suite: str | Path) -> dict[str, list[float]]:
    """A named suite (:data:`SUITES`, :data:`SUITE_ALIASES`) or a TOML file's
    ``[perturbations]`` table; bad names raise ``ValueError``."""
    name = suite_name(suite)
    if name in SUITES:
        return {k: list(v) for k, v in SUITES[name].items()}
    if Path(suite).suffix != ".toml" and not Path(suite).exists():
        raise ValueError(
            f"unknown suite {str(suite)!r}: a TOML file, or one of "
            f"{sorted([*SUITES, *SUITE_ALIASES])}"
        )
    try:
        import tomllib
    except ImportError:  # Python 3.10
        raise ValueError("--suite FILE needs Python ≥ 3.11 (tomllib)") from None
    try:
        data = tomllib.loads(Path(suite).read_text())
    except (OSError, tomllib.TOMLDecodeError) as exc:
        raise ValueError(f"cannot read suite {suite}: {exc}") from None
    return check_grid(data.get("perturbations"), str(suite))


def check_grid(grid: Any, where: str) -> dict[str, list[float]]:
    """``grid`` if it is a non-empty table of known perturbation → list of valid levels (a
    TOML suite, or a submission's claim); ``ValueError`` naming ``where`` otherwise."""
    if not isinstance(grid, dict) or not grid:
        raise ValueError(f"{where}: needs a [perturbations] table of name = [levels]")
    known = {f.name for f in dataclasses.fields(Perturbation)} - {"push_impulse", "push_steps"}
    for name, levels in grid.items():
        if name not in known | {"push"}:
            raise ValueError(
                f"{where}: unknown perturbation {name!r}; known: {sorted(known | {'push'})}"
            )
        if not isinstance(levels, list) or not levels:
            raise ValueError(f"{where}: {name} needs a list of levels")
        for level in levels:
            if isinstance(level, bool) or not isinstance(level, int | float):
                raise ValueError(f"{where}: {name} level {level!r} is not a number")
            perturbation(name, level)  # the ranges are checked by Perturbation itself
    return grid


def perturbation(name: str, level: float) -> Perturbation:
    """The :class:`Perturbation` of one cell."""
    if name == "push":
        return Perturbation(push_impulse=float(level), push_steps=(PUSH_STEP,))
    return Perturbation(**{name: level})


@dataclass
class Cell:
    backend: str
    perturbation: str  # "none" for the unperturbed cell
    level: float | None
    mean_return: float
    std_return: float
    walks: float
    retained: float = math.nan  # vs the unperturbed return on the same backend
    retained_train: float = math.nan  # vs the unperturbed return on the training backend


PARTIAL = "cells.partial.jsonl"
"""Cells finished so far, in the output directory while a suite runs (its first line says what
they were measured with); a killed suite resumes from it, and it is removed at the end."""

CellKey = tuple[str, str, float | None]


def plan(suite: dict[str, list[float]], backends: list[str]) -> list[CellKey]:
    """The cells in evaluation order: per backend, the unperturbed cell, then the grid."""
    grid = [("none", None)] + [(name, float(lv)) for name, levels in suite.items() for lv in levels]
    return [(backend, name, level) for backend in backends for name, level in grid]


def run_suite(
    run_dir: Path,
    suite: dict[str, list[float]],
    backends: list[str],
    episodes: int,
    seed: int,
    policy: str = "best",
    partial: Path | None = None,
    on_start: Callable[[int, int], None] | None = None,
    on_cell: Callable[[Cell], None] | None = None,
) -> tuple[list[Cell], float]:
    """Every cell of ``suite`` on each backend for a run's policy; returns the cells and the
    robustness score. With ``partial`` (a :data:`PARTIAL` file), each cell is appended to it
    as it finishes and the cells it already holds for the same policy, grid, backends,
    episodes and seed are reused (evaluation is deterministic, so a resumed suite gives what
    an uninterrupted one would). ``on_start(cells, reused)`` and ``on_cell(cell)`` report
    progress."""
    from bipedbench.training.environment import make_env
    from bipedbench.training.runs import read_run_config, restore_agent

    config = read_run_config(run_dir)
    if config.env.env:
        raise ValueError(
            f"{run_dir} trained on --env {config.env.env}: robustness needs a robot env"
        )
    env = make_env(config.env)
    try:
        agent, step = restore_agent(run_dir, env, policy)
    finally:
        env.close()
    key = {"policy": policy, "policy_step": step, "grid": suite, "backends": backends,
           "episodes": episodes, "seed": seed}  # fmt: skip
    done = _read_partial(partial, key) if partial else {}
    if partial:
        partial.parent.mkdir(parents=True, exist_ok=True)
        with partial.open("w") as f:  # rewritten: drops a torn last line and stale cells
            f.write(json.dumps({"key": key}) + "\n")
            f.writelines(json.dumps(dataclasses.asdict(c)) + "\n" for c in done.values())

    def record(cell: Cell) -> None:
        if partial:
            with partial.open("a") as f:
                f.write(json.dumps(dataclasses.asdict(cell)) + "\n")
        if on_cell:
            on_cell(cell)

    if on_start:
        on_start(len(plan(suite, backends)), len(done))
    return suite_cells(agent, config.env, suite, backends, episodes, seed, done, record)


def robustness_of_run(
    run_dir: Path,
    suite: str | Path = "standard",
    backends: list[str] | None = None,
    episodes: int = 10,
    seed: int | None = None,
    out: Path | None = None,
    on_start: Callable[[int, int], None] | None = None,
    on_cell: Callable[[Cell], None] | None = None,
) -> Path:
    """``bipedbench robustness``: the run's best policy on ``suite`` (a name of
    :data:`SUITES` or a TOML file) on ``backends`` (default: the run's, then the others),
    resumable through ``out/``:data:`PARTIAL`; writes :func:`write_outputs` to ``out``
    (default ``RUN/robustness``) and returns robustness.md's path."""
    from bipedbench.backends import BACKENDS
    from bipedbench.training.runs import read_run_config

    config = read_run_config(run_dir)
    grid = load_suite(suite)
    trained = config.env.backend or "pybullet"
    chosen = backends or [trained] + [b for b in BACKENDS.names() if b != trained]
    for b in chosen:
        BACKENDS.get(b)
    seed = config.train.seed if seed is None else seed
    out = out or run_dir / "robustness"
    cells, score = run_suite(run_dir, grid, chosen, episodes, seed, partial=out / PARTIAL,
                             on_start=on_start, on_cell=on_cell)  # fmt: skip
    meta = {"run_dir": str(run_dir), "suite": suite_name(suite), "grid": grid,
            "episodes": episodes, "backends": chosen, "seed": seed}  # fmt: skip
    table = write_outputs(cells, score, out, meta)
    (out / PARTIAL).unlink(missing_ok=True)
    return table


def _read_partial(path: Path, key: dict[str, Any]) -> dict[CellKey, Cell]:
    """The cells of ``path`` if its first line is ``key`` (as JSON), else none; unreadable
    lines (a suite killed mid-write) are skipped."""
    if not path.is_file():
        return {}
    lines = path.read_text().splitlines()
    try:
        if not lines or json.loads(lines[0]) != json.loads(json.dumps({"key": key})):
            return {}
    except json.JSONDecodeError:
        return {}
    done = {}
    for line in lines[1:]:
        try:
            cell = Cell(**json.loads(line))
        except (json.JSONDecodeError, TypeError):
            continue
        done[(cell.backend, cell.perturbation, cell.level)] = cell
    return done


def suite_cells(
    agent: Agent,
    env_config: EnvConfig,
    suite: dict[str, list[float]],
    backends: list[str],
    episodes: int,
    seed: int,
    done: dict[CellKey, Cell] | None = None,
    on_cell: Callable[[Cell], None] | None = None,
) -> tuple[list[Cell], float]:
    """Every cell of ``suite`` on each backend for ``agent``, trained on ``env_config`` (its
    backend is the training backend); returns the cells and the robustness score. Cells in
    ``done`` are taken as they are; ``on_cell`` gets each newly evaluated one."""
    from bipedbench.training.environment import make_env
    from bipedbench.training.evaluation import evaluate

    cells: list[Cell] = []
    for backend, name, level in plan(suite, backends):
        if done and (backend, name, level) in done:
            cells.append(dataclasses.replace(done[(backend, name, level)]))
            continue
        kwargs = dict(env_config.env_kwargs)
        if level is not None:
            kwargs["perturbation"] = perturbation(name, level)
        env = make_env(dataclasses.replace(env_config, backend=backend, env_kwargs=kwargs))
        try:
            result = evaluate(agent, env, episodes, seed)
        finally:
            env.close()
        cells.append(Cell(backend, name, level, result.mean_return, result.std_return,
                          result.walks_fraction))  # fmt: skip
        if on_cell:
            on_cell(cells[-1])
    base = {c.backend: c.mean_return for c in cells if c.perturbation == "none"}
    train = base.get(env_config.backend or "", next(iter(base.values())))
    for c in cells:
        c.retained = c.mean_return / base[c.backend] if base[c.backend] else math.nan
        c.retained_train = c.mean_return / train if train else math.nan
    scored = [
        c for c in cells if not (c.perturbation == "none" and c.backend == env_config.backend)
    ]
    score = float(np.mean([min(max(c.retained_train, 0.0), 1.0) for c in scored]))
    return cells, score


def write_outputs(cells: list[Cell], score: float, out: Path, meta: dict[str, Any]) -> Path:
    """robustness.csv, robustness.json (score and meta), robustness.md and robustness.png."""
    out.mkdir(parents=True, exist_ok=True)
    fields = [f.name for f in dataclasses.fields(Cell)]
    with (out / "robustness.csv").open("w", newline="") as f:
        writer = csv.DictWriter(f, fields)
        writer.writeheader()
        writer.writerows(dataclasses.asdict(c) for c in cells)
    (out / "robustness.json").write_text(json.dumps({**meta, "score": score}, indent=2) + "\n")
    lines = [
        f"Robustness score {score:.3f} on suite {meta.get('suite', 'custom')} (mean retained "
        "return, clipped to [0, 1], vs the unperturbed return on the training backend).",
        "",
        "| backend | perturbation | level | return | walks | retained (same backend) |",
        "|---|---|---:|---:|---:|---:|",
    ]
    for c in cells:
        level = "—" if c.level is None else f"{c.level:g}"
        walks = "—" if math.isnan(c.walks) else f"{c.walks:.0%}"
        lines.append(f"| {c.backend} | {c.perturbation} | {level} | {c.mean_return:.1f} ± "
                     f"{c.std_return:.1f} | {walks} | {c.retained:.2f} |")  # fmt: skip
    (out / "robustness.md").write_text("\n".join(lines) + "\n")
    _plot(cells, out / "robustness.png")
    return out / "robustness.md"


def _plot(cells: list[Cell], path: Path) -> None:
    from bipedbench.figures import pyplot as _pyplot
    from bipedbench.figures import save as _save

    plt = _pyplot()
    names = sorted({c.perturbation for c in cells} - {"none"})
    cols = min(3, max(1, len(names)))
    rows = max(1, math.ceil(len(names) / cols))
    fig, axes = plt.subplots(rows, cols, figsize=(4.2 * cols, 3.2 * rows), squeeze=False)
    for ax, name in zip(axes.flat, names, strict=False):
        for backend in sorted({c.backend for c in cells}):
            pts = sorted((c.level, c.mean_return) for c in cells
                         if c.backend == backend and c.perturbation == name)  # fmt: skip
            base = next(c.mean_return for c in cells
                        if c.backend == backend and c.perturbation == "none")  # fmt: skip
            line = ax.plot([p[0] for p in pts], [p[1] for p in pts], "o-", label=backend)
            ax.axhline(base, ls=":", color=line[0].get_color())
        ax.set_title(name)
        ax.set_ylabel("return Σ r^d")
        ax.grid(alpha=0.3)
    for ax in list(axes.flat)[len(names) :]:
        ax.axis("off")
    axes.flat[0].legend(fontsize=8)
    _save(fig, path)


@dataclass
class PushRecovery:
    """The largest impulse (N s) a policy survives, found by bisection, per direction."""

    backend: str
    direction: str  # "forward" (+x) or "backward" (−x)
    survived: float  # the largest impulse tried that it survived
    failed: float  # the smallest impulse tried that it did not
    probes: list[tuple[float, int]]  # (impulse, episodes survived) in the order tried


def push_recovery(
    run_dir: Path,
    backend: str,
    direction: str,
    episodes: int = 10,
    need: int = 8,
    high: float = 200.0,
    iterations: int = 7,
    seed: int = 0,
) -> PushRecovery:
    """Bisection on the impulse at :data:`PUSH_STEP`: an episode *survives* when it does not
    terminate (fall) before its end; a level passes when ≥ ``need`` of ``episodes`` survive.
    Starts from [0, ``high``] N s (``high`` is assumed to fail; if it passes, it is reported
    as survived). Each probe is ``episodes`` deterministic evaluation episodes."""
    from bipedbench.training.environment import episode_seed, make_env
    from bipedbench.training.evaluation import EVAL_STREAM, AgentPolicy
    from bipedbench.training.runs import read_run_config, restore_agent

    if direction not in ("forward", "backward"):
        raise ValueError(f"direction must be forward or backward, got {direction!r}")
    sign = 1.0 if direction == "forward" else -1.0
    config = read_run_config(run_dir)
    probes: list[tuple[float, int]] = []

    def survivors(impulse: float) -> int:
        kwargs = {**config.env.env_kwargs, "perturbation": perturbation("push", sign * impulse)}
        env = make_env(dataclasses.replace(config.env, backend=backend, env_kwargs=kwargs))
        try:
            agent, _ = restore_agent(run_dir, env, "best")
            policy = AgentPolicy(agent, env)
            alive = 0
            for i in range(episodes):
                obs, _ = env.reset(seed=episode_seed(seed, EVAL_STREAM, i))
                policy.reset()
                terminated = truncated = False
                while not (terminated or truncated):
                    obs, _, terminated, truncated, _ = env.step(policy(obs))
                alive += int(not terminated)
        finally:
            env.close()
        probes.append((impulse, alive))
        return alive

    lo, hi = 0.0, high
    if survivors(hi) >= need:
        return PushRecovery(backend, direction, hi, math.inf, probes)
    for _ in range(iterations):
        mid = 0.5 * (lo + hi)
        if survivors(mid) >= need:
            lo = mid
        else:
            hi = mid
    return PushRecovery(backend, direction, lo, hi, probes)


def push_momentum(backend: str, impulse: float, divisions: int = 1) -> np.ndarray:
    """The (x, z) momentum of Walker2d-v2 one control step after a pure +x push of
    ``impulse`` N s on the torso, in zero gravity from rest (its seed-0 reset pose), with the
    physics step divided by ``divisions`` (``benchmarks/experiments/push_momentum.py``; the
    push tests). Built through the backend interface: the robot without gravity, the env's
    push, the backend's momentum."""
    from bipedbench.backends import make_backend
    from bipedbench.envs.biped_env import BipedEnv
    from bipedbench.robots.registry import ROBOTS

    env = BipedEnv("walker2d", backend, "v2")
    env.reset(seed=0)
    start = env.state.joint_pos.copy()
    env.close()
    model = ROBOTS.get("walker2d").model("v2")
    robot = dataclasses.replace(
        model.description, gravity=0.0, substeps=model.description.substeps * divisions
    )
    sim = make_backend(backend, robot, model.sim_settings)
    try:
        sim.reset(start)
        sim.push(np.array([impulse, 0.0, 0.0]))
        sim.step(np.zeros(6))
        return sim.momentum()[[0, 2]]
    finally:
        sim.close()


def mujoco_push_momentum(impulse: float, divisions: int = 1) -> np.ndarray:
    """:func:`push_momentum` on MuJoCo."""
    return push_momentum("mujoco", impulse, divisions)


def pybullet_push_momentum(impulse: float) -> np.ndarray:
    """:func:`push_momentum` on PyBullet (at the env's own time step)."""
    return push_momentum("pybullet", impulse)
