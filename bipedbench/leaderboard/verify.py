"""``bipedbench leaderboard verify submission.zip``: check a submission without trusting it.

Nothing in the archive is unpickled or imported: ``submission.json`` is read as JSON and the
weights as safetensors (a format of raw tensors only). Checks, in order, each failing with
one line that names it: archive size, member count, sizes and paths (no absolute paths, no
``..``, no symlinks, nothing but ``submission.json`` and the declared weights); the JSON
Schema (``schema.json``); sha256 of every file; the env id against its declared robot,
backend and version (a released version); the agent in the installed registry (never from
the archive) and its config; every tensor's name, shape and dtype against the actor that
agent builds, and finiteness; then each seed's policy is re-evaluated on the declared env —
10 deterministic episodes on the suite's evaluation seeds for that seed, as in training — and
the claim is rejected when the re-evaluated mean return differs from the claimed best by more
than :data:`TOLERANCE` · |claim| + :data:`TOLERANCE_ABS`. On request (``--robustness``), each
seed's claimed robustness score is re-measured on the grid, simulators, episodes and seed it
declares, and rejected when off by more than :data:`ROBUSTNESS_TOLERANCE`.
"""

from __future__ import annotations

import json
import math
import stat
import zipfile
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path, PurePosixPath
from typing import Any

from bipedbench.leaderboard.submit import SubmissionError, sha256

MAX_ARCHIVE = 64 * 2**20
MAX_FILE = 32 * 2**20
MAX_JSON = 2**20
MAX_MEMBERS = 65
TOLERANCE = 0.05
TOLERANCE_ABS = 10.0
EPISODES = 10


ROBUSTNESS_TOLERANCE = 0.02
MAX_ROBUSTNESS_EPISODES = 100


@dataclass
class Verified:
    """A verified submission: its JSON, each seed's re-evaluated mean return and, when the
    grids were re-run, each claiming seed's re-run robustness score."""

    submission: dict[str, Any]
    reevaluated: dict[int, float]
    robustness: dict[int, float] = field(default_factory=dict)


def _fail(check: str, message: str) -> SubmissionError:
    return SubmissionError(f"{check}: {message}")


def schema() -> dict[str, Any]:
    return json.loads((resources.files("bipedbench.leaderboard") / "schema.json").read_text())


def read_archive(path: Path) -> tuple[dict[str, Any], dict[str, bytes]]:
    """The submission JSON and the weight files' bytes, after the archive checks."""
    path = Path(path)
    if not path.is_file():
        raise _fail("archive", f"{path} does not exist")
    if path.stat().st_size > MAX_ARCHIVE:
        raise _fail("size", f"archive is {path.stat().st_size} bytes; the limit is {MAX_ARCHIVE}")
    try:
        zf = zipfile.ZipFile(path)
    except zipfile.BadZipFile as exc:
        raise _fail("archive", f"not a zip file ({exc})") from None
    with zf:
        infos = zf.infolist()
        if len(infos) > MAX_MEMBERS:
            raise _fail("size", f"{len(infos)} files; the limit is {MAX_MEMBERS}")
        for info in infos:
            name = info.filename
            parts = PurePosixPath(name).parts
            if name.startswith(("/", "\\")) or "\\" in name or ".." in parts or ":" in name:
                raise _fail("paths", f"unsafe path {name!r} (absolute, '..' or backslash)")
            if stat.S_ISLNK(info.external_attr >> 16):
                raise _fail("paths", f"{name!r} is a symbolic link")
            if info.file_size > MAX_FILE:
                raise _fail("size", f"{name} is {info.file_size} bytes; the limit is {MAX_FILE}")
        names = [i.filename for i in infos]
        if "submission.json" not in names:
            raise _fail("schema", "no submission.json in the archive")
        if zf.getinfo("submission.json").file_size > MAX_JSON:
            raise _fail("size", f"submission.json exceeds {MAX_JSON} bytes")
        try:
            submission = json.loads(zf.read("submission.json"))
        except (json.JSONDecodeError, UnicodeDecodeError) as exc:
            raise _fail("schema", f"submission.json is not JSON ({exc})") from None
        _check_schema(submission)
        declared = set(submission["files"])
        extra = sorted(set(names) - declared - {"submission.json"})
        if extra:
            raise _fail(
                "files", f"unexpected file(s) {extra}: only submission.json and the weights"
            )
        missing = sorted(declared - set(names))
        if missing:
            raise _fail("files", f"declared but missing: {missing}")
        blobs = {name: zf.read(name) for name in sorted(declared)}
    for name, data in blobs.items():
        if sha256(data) != submission["files"][name]:
            raise _fail("hashes", f"sha256 of {name} does not match submission.json")
    for seed in submission["seeds"]:
        if seed["weights"] not in blobs:
            raise _fail("files", f"seed {seed['seed']}'s weights {seed['weights']} are not listed")
    return submission, blobs


def _check_schema(submission: Any) -> None:
    import jsonschema

    validator = jsonschema.Draft202012Validator(schema())
    errors = sorted(validator.iter_errors(submission), key=lambda e: list(e.absolute_path))
    if errors:
        e = errors[0]
        where = "/".join(str(p) for p in e.absolute_path) or "(top level)"
        raise _fail("schema", f"{where}: {e.message}")


def verify(
    path: Path, episodes: int = EPISODES, device: str = "cpu", robustness: bool = False
) -> Verified:
    """Every check of the module docstring; raises :class:`SubmissionError` at the first
    that fails. With ``robustness``, each seed's claimed robustness score is re-measured on
    its declared grid, backends, episodes and seed (:func:`_rerun_robustness`)."""
    import gymnasium as gym
    import numpy as np
    import torch
    from safetensors import SafetensorError
    from safetensors.torch import load as load_safetensors

    from bipedbench.agents import get_agent
    from bipedbench.envs import env_id
    from bipedbench.training.config import from_dict
    from bipedbench.training.evaluation import evaluate

    submission, blobs = read_archive(path)
    env = submission["env"]
    try:
        expected_id = env_id(env["robot"], env["backend"], env["version"])
    except ValueError as exc:
        raise _fail("env", str(exc)) from None
    if expected_id != env["id"]:
        raise _fail(
            "env", f"id {env['id']} is not {env['robot']} on {env['backend']} at {env['version']}"
        )
    try:
        agent_cls = get_agent(submission["agent"]["name"])
        config = from_dict(agent_cls.config_class, submission["agent"]["config"], "agent.config")
    except ValueError as exc:
        raise _fail("agent", str(exc)) from None
    try:
        made = gym.make(env["id"], **env["kwargs"])
    except (ValueError, TypeError) as exc:
        raise _fail("env", f"cannot make {env['id']} with {env['kwargs']}: {exc}") from None
    reevaluated: dict[int, float] = {}
    rerun: dict[int, float] = {}
    try:
        obs_dim, act_dim = made.observation_space.shape[0], made.action_space.shape[0]
        for seed in submission["seeds"]:
            agent = agent_cls(obs_dim, act_dim, config, torch.device(device))
            reference = agent.actor.state_dict()
            try:
                tensors = load_safetensors(blobs[seed["weights"]])
            except (SafetensorError, ValueError) as exc:
                raise _fail(
                    "tensors", f"{seed['weights']} is not valid safetensors ({exc})"
                ) from None
            if set(tensors) != set(reference):
                agent_name = submission["agent"]["name"]
                raise _fail(
                    "tensors",
                    f"{seed['weights']}: names {sorted(tensors)} are not the {agent_name} "
                    f"actor's {sorted(reference)}",
                )
            for name, ref in reference.items():
                t = tensors[name]
                if t.shape != ref.shape or t.dtype != ref.dtype:
                    raise _fail(
                        "tensors",
                        f"{seed['weights']}: {name} is {tuple(t.shape)} {t.dtype}, the actor "
                        f"needs {tuple(ref.shape)} {ref.dtype}",
                    )
                if not torch.isfinite(t).all():
                    raise _fail("tensors", f"{seed['weights']}: {name} holds NaN or inf")
            agent.actor.load_state_dict(tensors)
            result = evaluate(agent, made, episodes, int(seed["seed"]))
            claimed = float(seed["best_return"])
            allowed = TOLERANCE * abs(claimed) + TOLERANCE_ABS
            if not math.isfinite(result.mean_return) or abs(result.mean_return - claimed) > allowed:
                raise _fail(
                    "re-evaluation",
                    f"seed {seed['seed']} claims {claimed:.2f}, its policy scores "
                    f"{result.mean_return:.2f} (allowed ± {allowed:.2f})",
                )
            reevaluated[int(seed["seed"])] = float(np.float64(result.mean_return))
            if robustness and seed.get("robustness"):
                rerun[int(seed["seed"])] = _rerun_robustness(agent, env, seed)
    finally:
        made.close()
    return Verified(submission, reevaluated, rerun)


def _rerun_robustness(agent: Any, env: dict[str, Any], seed: dict[str, Any]) -> float:
    """The seed's robustness grid re-run with its policy; rejects a claim whose score is off
    by more than :data:`ROBUSTNESS_TOLERANCE`, or that does not say how it was measured."""
    from bipedbench.backends import BACKENDS
    from bipedbench.robustness import check_grid, suite_cells
    from bipedbench.training.config import EnvConfig

    claim = seed["robustness"]
    missing = [k for k in ("grid", "backends", "seed", "episodes") if k not in claim]
    if missing:
        raise _fail(
            "robustness", f"seed {seed['seed']}'s claim does not record its {', '.join(missing)}"
        )
    if not 1 <= claim["episodes"] <= MAX_ROBUSTNESS_EPISODES:
        raise _fail("robustness", f"episodes must be 1…{MAX_ROBUSTNESS_EPISODES}")
    unknown = [b for b in claim["backends"] if b not in BACKENDS]
    if unknown:
        raise _fail("robustness", f"unknown backend(s) {unknown}")
    try:
        grid = check_grid(claim["grid"], "robustness grid")
    except ValueError as exc:
        raise _fail("robustness", str(exc)) from None
    config = EnvConfig(backend=env["backend"], robot=env["robot"], version=env["version"],
                       env_kwargs=dict(env["kwargs"]))  # fmt: skip
    _, score = suite_cells(agent, config, grid, claim["backends"], claim["episodes"], claim["seed"])
    claimed = float(claim["score"])
    if not abs(score - claimed) <= ROBUSTNESS_TOLERANCE:
        raise _fail(
            "robustness",
            f"seed {seed['seed']} claims a robustness score of {claimed:.3f}, its grid re-run "
            f"scores {score:.3f} (allowed ± {ROBUSTNESS_TOLERANCE})",
        )
    return score
