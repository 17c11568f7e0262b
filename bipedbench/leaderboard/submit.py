"""``bipedbench submit RUN_DIR... -o submission.zip``: one method, one or more seeds."""

from __future__ import annotations

import csv
import json
import platform
import zipfile
from pathlib import Path
from typing import Any

import torch
from safetensors.torch import save as save_safetensors

from bipedbench.leaderboard.archive import (
    SCHEMA_VERSION,
    SubmissionError,
    read_archive,
    sha256,
    weights_name,
)
from bipedbench.training.checkpoint import read_json
from bipedbench.training.runs import ACTOR_FILE, load_policy, read_run_config


def actor_tensors(agent_state: dict[str, Any]) -> dict[str, torch.Tensor]:
    """The actor of a saved agent state, as a flat name → tensor dict (enough to act)."""
    actor = agent_state.get("actor")
    if not isinstance(actor, dict) or not actor:
        raise SubmissionError("the saved policy has no actor to submit")
    return {k: v.detach().contiguous().clone() for k, v in actor.items()}


def _seed_entry(run_dir: Path) -> tuple[dict[str, Any], bytes, dict[str, Any]]:
    config = read_run_config(run_dir)
    saved = read_json(run_dir / "config.json")
    summary_path = run_dir / "summary.json"
    if not summary_path.is_file() or read_json(summary_path).get("steps", 0) < config.train.steps:
        raise SubmissionError(f"{run_dir} has not finished its {config.train.steps} steps")
    if not any((run_dir / f).is_file() for f in ("best_policy.pt", ACTOR_FILE)):
        raise SubmissionError(
            f"{run_dir} has no best_policy.pt or {ACTOR_FILE} (no weights to submit)"
        )
    # the full best policy of a run, or the actor alone that a committed run keeps
    best, _ = load_policy(run_dir, "best")
    weights = save_safetensors(actor_tensors(best))
    with (run_dir / "evaluations.csv").open(newline="") as f:
        rows = list(csv.DictReader(f))
    curve = [[int(r["step"]), float(r["mean_return"])] for r in rows]
    best_row = max(rows, key=lambda r: float(r["mean_return"]))
    summary = read_json(summary_path)
    entry = {
        "seed": config.train.seed,
        "weights": weights_name(config.train.seed),
        "evaluations": curve,
        "best_return": float(best_row["mean_return"]),
        "best_step": int(best_row["step"]),
        "final_return": curve[-1][1],
        "walks": float(best_row["walks"]) if best_row.get("walks") not in (None, "") else None,
        "wall_time": summary.get("wall_time"),
        "robustness": _robustness_claim(run_dir),
    }
    return entry, weights, {"config": config, "saved": saved}


def _robustness_claim(run_dir: Path) -> dict[str, Any] | None:
    """The run's ``bipedbench robustness`` result (``RUN/robustness/robustness.json``), if
    it has one: the score with the suite and episodes it was measured with."""
    path = run_dir / "robustness" / "robustness.json"
    if not path.is_file():
        return None
    data = read_json(path)
    score = data.get("score")
    if not isinstance(score, int | float) or not 0.0 <= score <= 1.0:
        raise SubmissionError(f"{path}: no robustness score in [0, 1]")
    claim = {
        "score": float(score),
        "suite": str(data.get("suite", "")),
        "episodes": int(data.get("episodes", 0)),
    }
    # What the verifier needs to re-run the grid (robustness.json files before the seed was
    # recorded cannot be re-run).
    claim.update({k: data[k] for k in ("grid", "backends", "seed") if k in data})
    return claim


def make_submission(
    run_dirs: list[Path],
    out: Path,
    description: str = "",
    link: str = "",
    add_to: Path | None = None,
) -> dict[str, Any]:
    """Writes ``out`` (a zip) for ``run_dirs``: all one method on one env id and version;
    refuses unfinished runs, runs without weights, mixed envs or methods and repeated seeds.

    With ``add_to`` (an existing submission, verified like any other: schema, paths, hashes)
    the new seeds join its seeds: they must be the same method on the same env and bring
    seeds it does not have; its header (bipedbench version, commit, hardware, and the
    description and link unless new ones are given) stays, and ``out`` may be ``add_to``
    itself. The archive is written beside ``out`` and moved into place, so a failed write
    leaves ``out`` as it was."""
    if not run_dirs:
        raise SubmissionError("give at least one run directory")
    entries, blobs, first = [], {}, None
    for run_dir in run_dirs:
        entry, weights, info = _seed_entry(Path(run_dir))
        config, saved = info["config"], info["saved"]
        if config.env.env:
            raise SubmissionError(
                f"{run_dir} trained on --env {config.env.env}; the board is for robot envs"
            )
        key = _method_key(saved.get("gym_id"), config.env.env_kwargs, config.agent,
                          config.agent_config, config.reward, config.train.steps)  # fmt: skip
        if first is None:
            first = (key, config, saved)
        elif key != first[0]:
            raise SubmissionError(
                f"{run_dir} differs from {run_dirs[0]} (env, env kwargs, agent, config, reward "
                "or steps): a submission is one method on one env"
            )
        if entry["weights"] in blobs:
            raise SubmissionError(f"seed {entry['seed']} appears twice")
        entries.append(entry)
        blobs[entry["weights"]] = weights
    key, config, saved = first
    if add_to is not None:
        submission, old_blobs = _extended(Path(add_to), key, entries)
        blobs = {**old_blobs, **blobs}
        entries = [*submission["seeds"], *entries]
        if description or link:
            submission["method"] = {"description": description, "link": link}
    else:
        submission = _header(config, saved, description, link, Path(run_dirs[0]))
    submission["seeds"] = sorted(entries, key=lambda e: e["seed"])
    submission["files"] = {name: sha256(data) for name, data in sorted(blobs.items())}
    out.parent.mkdir(parents=True, exist_ok=True)
    partial = out.with_name(out.name + ".partial")
    try:
        with zipfile.ZipFile(partial, "w", zipfile.ZIP_DEFLATED) as zf:
            zf.writestr("submission.json", json.dumps(submission, indent=2) + "\n")
            for name, data in sorted(blobs.items()):
                zf.writestr(name, data)
        partial.replace(out)
    finally:
        partial.unlink(missing_ok=True)
    return submission


def _method_key(gym_id, env_kwargs, agent, agent_config, reward, steps) -> tuple:
    """What makes two runs the same method on the same env (one submission)."""
    return (gym_id, json.dumps(env_kwargs, sort_keys=True), agent,
            json.dumps(agent_config, sort_keys=True), reward, steps)  # fmt: skip


def _extended(
    archive: Path, key: tuple, entries: list[dict[str, Any]]
) -> tuple[dict[str, Any], dict[str, bytes]]:
    """The submission in ``archive`` and its weights, after checking that ``entries`` (seed
    entries of the method ``key``) may join it."""
    submission, blobs = read_archive(archive)
    env, agent = submission["env"], submission["agent"]
    theirs = _method_key(env["id"], env["kwargs"], agent["name"], agent["config"],
                         submission["reward"], submission["steps"])  # fmt: skip
    if theirs != key:
        fields = ("env id", "env kwargs", "agent", "agent config", "reward", "steps")
        differ = [f for f, a, b in zip(fields, theirs, key, strict=True) if a != b]
        raise SubmissionError(
            f"the runs are not the method of {archive} (they differ in {', '.join(differ)})"
        )
    have = {s["seed"] for s in submission["seeds"]}
    again = sorted(have & {e["seed"] for e in entries})
    if again:
        raise SubmissionError(f"{archive} already has seed(s) {again}")
    return submission, blobs


def _threads_used(saved: dict[str, Any], run_dir: Path) -> int | None:
    """The torch threads the run used: its ``--threads`` when a number, else (``auto``,
    the default) the count its train.csv recorded, else unknown."""
    threads = saved.get("threads")
    if isinstance(threads, int) and not isinstance(threads, bool):
        return threads
    try:
        with (run_dir / "train.csv").open(newline="") as f:
            rows = [r for r in csv.DictReader(f) if r.get("threads")]
        return int(rows[-1]["threads"]) if rows else None
    except (OSError, ValueError, KeyError):
        return None


def _header(
    config: Any, saved: dict[str, Any], description: str, link: str, run_dir: Path
) -> dict[str, Any]:
    """A new submission's fields besides its seeds and files."""
    versions = saved.get("versions", {})
    return {
        "schema_version": SCHEMA_VERSION,
        "env": {
            "id": saved["gym_id"],
            "robot": config.env.robot,
            "backend": config.env.backend,
            "version": config.env.version,
            "kwargs": config.env.env_kwargs,
        },
        "bipedbench": {
            "version": versions.get("bipedbench", "?"),
            "git_commit": saved.get("git_commit"),
        },
        "agent": {"name": config.agent, "config": config.agent_config},
        "reward": config.reward,
        "steps": config.train.steps,
        "method": {"description": description, "link": link},
        "hardware": {
            "machine": platform.machine(),
            "python": platform.python_version(),
            "device": saved.get("device"),
            "threads": _threads_used(saved, run_dir),
        },
    }
