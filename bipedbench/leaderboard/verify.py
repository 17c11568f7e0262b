"""``bipedbench leaderboard verify submission.zip``: check a submission without trusting it.

The archive is read by :mod:`bipedbench.leaderboard.archive` (bounded reads, the file rules,
strict JSON, the schema, unique seeds with distinct weights, hashes). Then the verifier, not
the submitter, decides how the policy is measured:

- **The env is the table's.** The evaluation env is the declared env id built with only the
  kwargs that define a table (:data:`TABLE_KWARGS`); any other kwarg is rejected, so nothing
  else a submitter writes reaches ``gym.make``. A submission is measured on every table env
  it is valid for (:func:`table_envs`: Walker2d v1 and v2 share the model figures, the
  observation and the action), and the board marks the one it trained on.
- **The episodes are the board's.** Episode i of every measurement is reset with seed
  ``BOARD_SEED`` + i (:mod:`bipedbench.training.evaluation`), the same for every entry and
  every seed; the seed number in the JSON is a label and chooses nothing.
- **The network is checked before it is built.** The declared agent config must stay within
  :data:`MAX_CONFIG_INT`; the agent is first built on PyTorch's ``meta`` device (no memory),
  its state counted against :data:`MAX_AGENT_NUMEL`, its window against :data:`MAX_WINDOW`,
  and its actor's names, shapes and dtypes compared with the safetensors header; only then
  is it built for real, and the tensors loaded and checked finite.
- **Nothing is measured before every check that needs no episode.** :func:`precheck` reads
  the archive, checks the env, the agent's caps and the per-archive bounds, and hashes each
  seed's tensors (:func:`~bipedbench.leaderboard.archive.tensor_digest`: two seeds may not
  hold the same, however the files are written), without an env; :func:`measure` then makes
  the table envs and checks every seed's tensors on each before its first episode. A board
  build compares the digests with the board's between the two, so a copy runs no episode.
- **What the board shows as measured is measured here**: each seed's mean return over
  ``episodes`` (default ``BOARD_EPISODES``, 100) deterministic episodes of Σ r^d, its walking
  fraction (the robot's verdict, :mod:`bipedbench.analysis.walking`) and mean episode length,
  under a time budget per seed and table (:data:`TIME_BUDGET`) and one per archive
  (:data:`ARCHIVE_TIME_BUDGET`); an archive of more than :data:`MAX_SEEDS` seeds or
  :data:`MAX_EPISODES_PER_ARCHIVE` episodes in all is rejected before any episode runs.
- **Claims are labelled claims.** The paper's statistic — the highest 10-episode test return
  seen during training — cannot be re-measured; a claim of it above what the policy reaches
  in any board episode (:data:`TOLERANCE` · |x| + :data:`TOLERANCE_ABS`) is rejected, and the
  board shows it as claimed, with the steps, wall time and hardware.
- **Robustness claims carry their grid.** A claim without a valid grid, simulators, episodes
  and seed is shown as absent; with ``robustness=True`` each claim is re-run and rejected when
  off by more than :data:`ROBUSTNESS_TOLERANCE`.

Every rejection is a :class:`SubmissionError` of one line naming the check.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from bipedbench.leaderboard.archive import (  # noqa: F401  (SubmissionError: this module's API)
    SubmissionError,
    fail,
    read_archive,
    tensor_digest,
    tensor_header,
)
from bipedbench.training.evaluation import BOARD_EPISODES, EvalResult, board_seeds

#: Env kwargs that define a table of their own (name → accepted values). ``paper`` is the
#: default joint ranges, the same table as no kwarg.
TABLE_KWARGS: dict[str, tuple[str, ...]] = {"joint_ranges": ("paper", "roboschool")}
_DEFAULT_KWARGS = {"joint_ranges": "paper"}
#: Versions measured side by side: the same model figures, observation and action.
TABLE_FAMILIES: dict[str, tuple[tuple[str, ...], ...]] = {"walker2d": (("v1", "v2"),)}
#: Caps on a declared agent, checked before any network is built.
MAX_CONFIG_INT = 4096
MAX_AGENT_NUMEL = 2**24
MAX_WINDOW = 64
#: Seconds one seed's measurement on one table may take (100 episodes of at most 1000
#: steps; an honest policy needs a fraction of it, a runaway config is stopped).
TIME_BUDGET = 900.0
#: Bounds per archive, checked before any episode runs (seeds, episodes) or while it is
#: measured (time): the paper reports 5 seeds, so 10 is room for more; 100 episodes per
#: seed on each of at most two table envs; and all of an archive's measurements within
#: ARCHIVE_TIME_BUDGET seconds, whatever each one's own budget left.
MAX_SEEDS = 10
MAX_EPISODES_PER_ARCHIVE = MAX_SEEDS * BOARD_EPISODES * 2
ARCHIVE_TIME_BUDGET = 7200.0
#: The board's protocol version: a change of the episodes' reset seeds, the tables, the
#: walking verdict or the measurement bumps it, and cached verifications of the previous
#: version are measured anew (``leaderboard build``'s cache keys on it).
PROTOCOL_VERSION = 2
TOLERANCE = 0.05
TOLERANCE_ABS = 10.0
ROBUSTNESS_TOLERANCE = 0.02
MAX_ROBUSTNESS_EPISODES = 100


@dataclass
class Verified:
    """A verified submission: its JSON, the env it trained on, each seed measured on each
    table env, the robustness claims that carry their grid and, when re-run, their scores."""

    submission: dict[str, Any]
    trained_on: str
    kwargs: dict[str, Any]
    scores: dict[str, dict[int, EvalResult]]
    robustness_claims: dict[int, dict[str, Any]] = field(default_factory=dict)
    robustness: dict[int, float] = field(default_factory=dict)

    @property
    def reevaluated(self) -> dict[int, float]:
        """Each seed's board return on the env it trained on."""
        return {k: v.mean_return for k, v in self.scores[self.trained_on].items()}


def table_kwargs(kwargs: dict[str, Any]) -> dict[str, Any]:
    """The submission's env kwargs as a table's (defaults dropped); rejects any other."""
    out = {}
    for key, value in kwargs.items():
        if key not in TABLE_KWARGS:
            raise fail("env", f"env kwarg {key!r} is not part of any table; tables take only "
                       f"{sorted(TABLE_KWARGS)}")  # fmt: skip
        if value not in TABLE_KWARGS[key]:
            raise fail("env", f"{key}={value!r} is not a table; one of {TABLE_KWARGS[key]}")
        if _DEFAULT_KWARGS.get(key) != value:
            out[key] = value
    return out


def table_envs(robot: str, backend: str, version: str) -> list[tuple[str, str]]:
    """(env id, version) of every table a submission trained on ``version`` is measured on:
    its own first, then the versions of its family (:data:`TABLE_FAMILIES`)."""
    from bipedbench.envs import env_id

    versions = [version]
    for family in TABLE_FAMILIES.get(robot, ()):
        if version in family:
            versions += [v for v in family if v != version]
    return [(env_id(robot, backend, v), v) for v in versions]


def protocol_key(episodes: int = BOARD_EPISODES, robustness: bool = False) -> dict[str, Any]:
    """What a verification's result depends on besides the archive's bytes: the protocol
    version and its parts (a cached verification is valid only under an equal key)."""
    from bipedbench.analysis.walking import VERDICT_VERSION
    from bipedbench.training.evaluation import BOARD_SEED

    return {"protocol": PROTOCOL_VERSION, "episodes": episodes, "board_seed": BOARD_SEED,
            "verdict": VERDICT_VERSION, "robustness": robustness,
            "tables": {k: [list(f) for f in v] for k, v in TABLE_FAMILIES.items()},
            "table_kwargs": {k: list(v) for k, v in TABLE_KWARGS.items()}}  # fmt: skip


def check_archive_bounds(n_seeds: int, n_tables: int, episodes: int) -> None:
    """Rejects an archive whose measurement would exceed the per-archive bounds
    (:data:`MAX_SEEDS`, :data:`MAX_EPISODES_PER_ARCHIVE`), before any episode runs."""
    if n_seeds > MAX_SEEDS:
        raise fail("bounds", f"{n_seeds} seeds; an archive holds at most {MAX_SEEDS}")
    total = n_seeds * n_tables * episodes
    if total > MAX_EPISODES_PER_ARCHIVE:
        raise fail("bounds", f"{n_seeds} seeds × {n_tables} table env(s) × {episodes} "
                   f"episodes = {total}; an archive may cost at most "
                   f"{MAX_EPISODES_PER_ARCHIVE} episodes")  # fmt: skip


@dataclass
class Checked:
    """An archive that passed every check that needs no env (:func:`precheck`): its JSON,
    the weight files' bytes, the table kwargs, the agent and config, the table envs, and
    each seed's :func:`~bipedbench.leaderboard.archive.tensor_digest` (seed order)."""

    path: Path
    submission: dict[str, Any]
    blobs: dict[str, bytes]
    kwargs: dict[str, Any]
    agent_cls: type
    config: Any
    tables: list[tuple[str, str]]
    weights: list[str]


def precheck(path: Path, episodes: int = BOARD_EPISODES) -> Checked:
    """The checks of the module docstring that need no env: the archive's reading, schema
    and file rules, the env id and kwargs, the agent's config caps, the per-archive bounds,
    and every seed's weights distinct by their tensors (not only by their bytes)."""
    from bipedbench.envs import env_id

    submission, blobs = read_archive(path)
    env = submission["env"]
    try:
        expected_id = env_id(env["robot"], env["backend"], env["version"])
    except ValueError as exc:
        raise fail("env", str(exc)) from None
    if expected_id != env["id"]:
        raise fail(
            "env", f"id {env['id']} is not {env['robot']} on {env['backend']} at {env['version']}"
        )
    kwargs = table_kwargs(env["kwargs"])
    agent_cls, config = _agent_config(submission["agent"])
    seeds = submission["seeds"]
    tables = table_envs(env["robot"], env["backend"], env["version"])
    check_archive_bounds(len(seeds), len(tables), episodes)
    weights: list[str] = []
    for seed in seeds:
        digest = tensor_digest(blobs[seed["weights"]], seed["weights"])
        if digest in weights:
            twin = seeds[weights.index(digest)]["weights"]
            raise fail("seeds", f"{seed['weights']} holds the same tensors as {twin}: one "
                       "policy cannot pose as several seeds")  # fmt: skip
        weights.append(digest)
    return Checked(Path(path), submission, blobs, kwargs, agent_cls, config, tables, weights)


def verify(
    path: Path,
    episodes: int = BOARD_EPISODES,
    device: str = "cpu",
    robustness: bool = False,
    time_budget: float = TIME_BUDGET,
    archive_budget: float = ARCHIVE_TIME_BUDGET,
) -> Verified:
    """Every check of the module docstring; raises :class:`SubmissionError` at the first
    that fails. ``time_budget`` bounds one seed's measurement on one table env,
    ``archive_budget`` all of the archive's (seconds)."""
    started = time.monotonic()
    checked = precheck(path, episodes)
    return measure(checked, episodes, device, robustness, time_budget, started + archive_budget)


def measure(
    checked: Checked,
    episodes: int = BOARD_EPISODES,
    device: str = "cpu",
    robustness: bool = False,
    time_budget: float = TIME_BUDGET,
    archive_deadline: float | None = None,
) -> Verified:
    """The checks of a :func:`precheck`-ed archive that need its table envs: every seed's
    tensors against the declared actor on every table env, all before the first episode;
    then each seed measured on each table and its claims checked. ``archive_deadline``
    (``time.monotonic()``; default: :data:`ARCHIVE_TIME_BUDGET` from now) bounds them all."""
    import torch

    from bipedbench.training.environment import make_pinned

    if archive_deadline is None:
        archive_deadline = time.monotonic() + ARCHIVE_TIME_BUDGET
    submission, blobs, kwargs = checked.submission, checked.blobs, checked.kwargs
    env, seeds = submission["env"], submission["seeds"]
    made: dict[str, Any] = {}
    dims: dict[str, tuple[int, int]] = {}  # table → (observation, action) sizes
    tensors: dict[str, dict[int, dict[str, Any]]] = {}
    try:
        for table_id, _version in checked.tables:
            try:
                made[table_id] = make_pinned(table_id, **kwargs)
            except (ValueError, TypeError) as exc:
                if table_id == env["id"]:
                    raise fail("env", f"cannot make {table_id} with {kwargs}: {exc}") from None
                continue  # a sibling version that does not take this table's kwargs
            space = made[table_id]
            dims[table_id] = (space.observation_space.shape[0], space.action_space.shape[0])
            tensors[table_id] = {
                s["seed"]: _checked_tensors(checked.agent_cls, checked.config, *dims[table_id],
                                            blobs[s["weights"]], s["weights"])
                for s in seeds
            }  # fmt: skip
        scores: dict[str, dict[int, EvalResult]] = {}
        for table_id, table_env in made.items():
            scores[table_id] = {}
            for seed in seeds:
                agent = _policy(checked, dims[table_id], tensors[table_id][seed["seed"]],
                                torch.device(device))  # fmt: skip
                scores[table_id][seed["seed"]] = _measure(
                    agent,
                    table_env,
                    episodes,
                    time_budget,
                    f"seed {seed['seed']} on {table_id}",
                    archive_deadline,
                )
    finally:
        for table_env in made.values():
            table_env.close()
    trained = scores[env["id"]]
    for seed in seeds:
        _check_claim(seed, trained[seed["seed"]])
    claims = {s["seed"]: s["robustness"] for s in seeds if _valid_claim(s.get("robustness"))}
    result = Verified(submission, env["id"], kwargs, scores, claims)
    if robustness:
        for seed in seeds:
            if seed.get("robustness"):
                agent = _policy(checked, dims[env["id"]], tensors[env["id"]][seed["seed"]],
                                torch.device(device))  # fmt: skip
                result.robustness[seed["seed"]] = _rerun_robustness(agent, env, kwargs, seed)
    return result


def _agent_config(agent: dict[str, Any]) -> tuple[type, Any]:
    """The registered agent class and its config, within :data:`MAX_CONFIG_INT`."""
    from bipedbench.agents import get_agent
    from bipedbench.training.config import from_dict

    for key, value in agent["config"].items():
        values = value if isinstance(value, list) else [value]
        for v in values:
            if isinstance(v, int | float) and not isinstance(v, bool) and abs(v) > MAX_CONFIG_INT:
                raise fail("agent", f"config {key} = {v} exceeds the verifier's cap of "
                           f"{MAX_CONFIG_INT}")  # fmt: skip
    try:
        agent_cls = get_agent(agent["name"])
        return agent_cls, from_dict(agent_cls.config_class, agent["config"], "agent.config")
    except ValueError as exc:
        raise fail("agent", str(exc)) from None


_DTYPES = {"F64": "float64", "F32": "float32", "F16": "float16", "BF16": "bfloat16"}


def _numel(state: Any) -> int:
    import torch

    if isinstance(state, torch.Tensor):
        return state.numel()
    if isinstance(state, dict):
        return sum(_numel(v) for v in state.values())
    if isinstance(state, list | tuple):
        return sum(_numel(v) for v in state)
    return 0


def _checked_tensors(
    agent_cls: type, config: Any, obs_dim: int, act_dim: int, blob: bytes, name: str
) -> dict[str, Any]:
    """The archive's actor tensors of one seed, after the checks of the module docstring
    (the declared network is sized on the ``meta`` device first); nothing is built."""
    import torch
    from safetensors import SafetensorError
    from safetensors.torch import load as load_safetensors

    try:
        sized = agent_cls(obs_dim, act_dim, config, torch.device("meta"))
        numel = _numel(sized.state_dict())
        window = int(sized.window)
        reference = {k: (str(v.dtype).removeprefix("torch."), tuple(v.shape))
                     for k, v in sized.actor.state_dict().items()}  # fmt: skip
    except (ValueError, TypeError, RuntimeError, AttributeError) as exc:
        raise fail("agent", f"the declared agent cannot be built ({exc})") from None
    if numel > MAX_AGENT_NUMEL:
        raise fail("agent", f"the declared agent has {numel} parameters; the cap is "
                   f"{MAX_AGENT_NUMEL}")  # fmt: skip
    if not 1 <= window <= MAX_WINDOW:
        raise fail("agent", f"the declared window {window} is outside 1…{MAX_WINDOW}")
    header = tensor_header(blob, name)
    declared = {k: (_DTYPES.get(d, d), s) for k, (d, s) in header.items()}
    if set(declared) != set(reference):
        raise fail("tensors", f"{name}: names {sorted(declared)[:8]} are not the actor's "
                   f"{sorted(reference)[:8]}")  # fmt: skip
    for key, (dtype, shape) in reference.items():
        if declared[key] != (dtype, shape):
            d, s = declared[key]
            raise fail("tensors", f"{name}: {key} is {s} {d}, the actor needs {shape} {dtype}")
    try:
        tensors = load_safetensors(blob)
    except (SafetensorError, ValueError) as exc:
        raise fail("tensors", f"{name} is not valid safetensors ({exc})") from None
    for key, t in tensors.items():
        if not torch.isfinite(t).all():
            raise fail("tensors", f"{name}: {key} holds NaN or inf")
    return tensors


def _policy(checked: Checked, dims: tuple[int, int], tensors: dict[str, Any], device: Any) -> Any:
    """The agent for an env of ``dims`` (observation, action) with the checked actor
    ``tensors`` loaded."""
    agent = checked.agent_cls(*dims, checked.config, device)
    agent.actor.load_state_dict(tensors)
    return agent


def _measure(
    agent: Any, env: Any, episodes: int, budget: float, what: str, archive_deadline: float
) -> EvalResult:
    from bipedbench.training.evaluation import EvaluationTimeout, evaluate

    own = time.monotonic() + budget
    try:
        result = evaluate(agent, env, episodes, 0, reset_seeds=board_seeds(episodes),
                          deadline=min(own, archive_deadline))  # fmt: skip
    except EvaluationTimeout:
        if archive_deadline < own:
            raise fail("time budget", f"{what}: the archive's measurements ran past its "
                       "total budget") from None  # fmt: skip
        raise fail("time budget", f"{what}: {episodes} episodes ran past {budget:.0f} s") from None
    if not np.all(np.isfinite(result.returns)):
        raise fail("re-evaluation", f"{what}: the policy's returns are not finite")
    return result


def _check_claim(seed: dict[str, Any], score: EvalResult) -> None:
    """The claimed highest test return cannot exceed what the policy reaches in any board
    episode (a 10-episode mean of the same policy does not either, up to the tolerance)."""
    claimed, reached = float(seed["best_return"]), float(score.returns.max())
    allowed = reached + TOLERANCE * abs(reached) + TOLERANCE_ABS
    if claimed > allowed:
        raise fail(
            "re-evaluation",
            f"seed {seed['seed']} claims {claimed:.2f}, its policy's best board episode "
            f"scores {reached:.2f} (allowed up to {allowed:.2f})",
        )


def _valid_claim(claim: Any) -> bool:
    """Whether a robustness claim says how it was measured (a grid of known perturbations
    at valid levels, known simulators, episodes, seed): otherwise it is shown as absent."""
    from bipedbench.backends import BACKENDS
    from bipedbench.experiments.robustness import check_grid

    if not claim or any(k not in claim for k in ("grid", "backends", "seed", "episodes")):
        return False
    if not 1 <= claim["episodes"] <= MAX_ROBUSTNESS_EPISODES:
        return False
    if any(b not in BACKENDS for b in claim["backends"]):
        return False
    try:
        check_grid(claim["grid"], "robustness grid")
    except ValueError:
        return False
    return True


def _rerun_robustness(
    agent: Any, env: dict[str, Any], kwargs: dict[str, Any], seed: dict[str, Any]
) -> float:
    """The seed's robustness grid re-run with its policy; rejects a claim whose score is off
    by more than :data:`ROBUSTNESS_TOLERANCE`, or that does not say how it was measured."""
    from bipedbench.backends import BACKENDS
    from bipedbench.experiments.robustness import check_grid, suite_cells
    from bipedbench.training.config import EnvConfig

    claim = seed["robustness"]
    missing = [k for k in ("grid", "backends", "seed", "episodes") if k not in claim]
    if missing:
        raise fail(
            "robustness", f"seed {seed['seed']}'s claim does not record its {', '.join(missing)}"
        )
    if not 1 <= claim["episodes"] <= MAX_ROBUSTNESS_EPISODES:
        raise fail("robustness", f"episodes must be 1…{MAX_ROBUSTNESS_EPISODES}")
    unknown = [b for b in claim["backends"] if b not in BACKENDS]
    if unknown:
        raise fail("robustness", f"unknown backend(s) {unknown}")
    try:
        grid = check_grid(claim["grid"], "robustness grid")
    except ValueError as exc:
        raise fail("robustness", str(exc)) from None
    config = EnvConfig(backend=env["backend"], robot=env["robot"], version=env["version"],
                       env_kwargs=dict(kwargs))  # fmt: skip
    _, score = suite_cells(agent, config, grid, claim["backends"], claim["episodes"], claim["seed"])
    claimed = float(claim["score"])
    if not abs(score - claimed) <= ROBUSTNESS_TOLERANCE:
        raise fail(
            "robustness",
            f"seed {seed['seed']} claims a robustness score of {claimed:.3f}, its grid re-run "
            f"scores {score:.3f} (allowed ± {ROBUSTNESS_TOLERANCE})",
        )
    if not math.isfinite(score):
        raise fail("robustness", f"seed {seed['seed']}'s grid re-run is not finite")
    return score
