"""``bipedbench leaderboard build --submissions DIR --out site/``: the board from submissions.

Every ``*.zip`` in the directory is verified (:func:`bipedbench.leaderboard.verify.verify`);
an archive that fails in any way — a rejected check, or anything else that goes wrong while
reading it — is listed under "Rejected" with its one-line reason, and the rest of the board
is built. Archives are read in the order they entered the board's git repository (the first
commit that added each; not yet committed: last): an archive identical to one already read is
listed once, and one holding weights (the same tensors) that an earlier archive already has
is rejected, naming it — a copy never displaces its original, whatever its name, description
or claims. Copies and every rule that needs no env are refused before any episode runs
(``verify.precheck``). The verdict on each archive, accepted or rejected, is cached in
``OUT/verifications/`` under the archive's sha256 and the verifier's protocol
(``verify.protocol_key``): an archive is measured at most once per protocol, a protocol
change measures all, ``--no-cache`` forces it, and a cache file that does not parse is
measured anew. Not cached: a copy (the board decides it, in milliseconds), an ``agent``
rejection (it depends on the agents installed where the board is built) and a failure of the
host (OSError, MemoryError, ImportError). The statistics (rliable's interval estimates,
probabilities of improvement) and the figures are kept there too (:data:`STATISTICS`), under
their inputs: a rebuild recomputes only the tables that changed and redraws a figure only when
it changed.

One table per evaluation env (the env id and the kwargs that define a table): an env id
names its backend, so a table never mixes simulators. A submission appears in every table
env it is valid for (``verify.table_envs``: Walker2d v1 and v2), marked with the env it
trained on. Columns, **measured** by the verifier on the board's episodes (the same reset
seeds for every entry): each seed's mean return over the episodes, aggregated over seeds as
the IQM with its 95 % stratified-bootstrap CI (rliable; the ranking), mean ± SD, the optimality
gap (normalised by the table's best seed), the probability of beating the table's TD3 entry
trained on its env,
the fraction of episodes that walk and the mean episode length. **Claimed** (italic, never
re-measured): the paper's statistic — each seed's highest 10-episode test return during
training, checked only to be reachable by its policy —, steps, wall time, hardware, and the
robustness score unless the board was built with ``--robustness``. The paper's reported
numbers appear as a labelled reference row on its env (never as an entry). Markdown cells
are escaped. Outputs: ``LEADERBOARD.md``, ``index.html`` (one self-contained page),
``interval_estimates.png`` and ``performance_profiles.png``.
"""

from __future__ import annotations

import functools
import html
import math
import time
import warnings
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from bipedbench.experiments import paper
from bipedbench.experiments.robustness import suite_of
from bipedbench.leaderboard.archive import (
    MAX_ARCHIVE,
    SubmissionError,
    read_archive,
    sha256,
    tensor_digest,
)
from bipedbench.leaderboard.verify import ARCHIVE_TIME_BUDGET, Verified
from bipedbench.training.evaluation import BOARD_EPISODES, BOARD_SEED


@dataclass
class Entry:
    """A verified submission on one table env, as the board shows it."""

    file: str
    env_id: str  # the table env it was measured on
    trained_on: str
    env_kwargs: dict
    agent: str
    reward: str
    description: str
    steps: int  # claimed
    claimed: np.ndarray  # highest test return per seed during training, claimed
    verified: np.ndarray  # per seed, the board return (mean over the board's episodes)
    walks: list[float]  # per seed, the fraction of board episodes that walk (measured)
    lengths: list[float]  # per seed, the mean board episode length (measured)
    robustness: list[float]  # scores of the seeds with a valid claim: re-run, or as claimed
    robustness_rerun: bool
    robustness_suites: list[str]  # per claiming seed, the suite its grid is (robustness.py)
    wall_time: float | None  # claimed
    hardware: str  # claimed
    date: str

    @property
    def label(self) -> str:
        name = paper.method_of(self.agent, self.reward)
        base = paper.ALL_METHODS[name].label if name else f"{self.agent} + {self.reward}"
        return f"{base} ({self.description})" if self.description else base

    @property
    def table(self) -> str:
        kwargs = ", ".join(f"{k}={v}" for k, v in sorted(self.env_kwargs.items()))
        return f"{self.env_id}" + (f" ({kwargs})" if kwargs else "")


def one_line(exc: BaseException) -> str:
    text = " ".join(str(exc).split())
    if not isinstance(exc, SubmissionError):
        text = f"verifier: {type(exc).__name__}: {text}"
    return text[:300] + ("…" if len(text) > 300 else "")


@dataclass(frozen=True)
class Arrival:
    """When an archive entered the board's repository: the first commit that added it
    (time, then commit order), or, not yet committed, after every committed one."""

    path: Path
    committed: float | None  # commit time, s since the epoch; None: not in the repository
    order: int  # position in the repository's history (0: oldest); untracked: after all

    @property
    def date(self) -> str:
        when = self.committed if self.committed is not None else self.path.stat().st_mtime
        return time.strftime("%Y-%m-%d", time.gmtime(when))


def arrivals(directory: Path) -> list[Arrival]:
    """The archives of ``directory`` in the order they entered its git repository (the
    first commit that added each; the submitter controls neither it nor the maintainer's
    merge), archives not yet committed last, by modification time then name."""
    import subprocess

    paths = sorted(Path(directory).glob("*.zip"))
    first: dict[str, tuple[int, float]] = {}
    try:
        log = subprocess.run(
            ["git", "log", "--reverse", "--diff-filter=A", "--name-only", "--format=@%ct",
             "--", "."],
            cwd=directory, capture_output=True, text=True, timeout=60, check=True,
        ).stdout  # fmt: skip
        top = subprocess.run(["git", "rev-parse", "--show-toplevel"], cwd=directory,
                             capture_output=True, text=True, timeout=60, check=True)  # fmt: skip
        root = Path(top.stdout.strip())
    except (OSError, subprocess.SubprocessError):
        log, root = "", Path(directory)
    stamp, n = 0.0, 0
    for line in log.splitlines():
        if line.startswith("@"):
            stamp = float(line[1:])
        elif line.strip():
            name = str((root / line.strip()).resolve())
            if name not in first:
                first[name] = (n, stamp)
                n += 1
    out = []
    for path in paths:
        order, when = first.get(str(path.resolve()), (None, None))
        out.append(Arrival(path, when, n + 1 if order is None else order))
    return sorted(out, key=lambda a: (a.order, a.path.stat().st_mtime, a.path.name))


#: Where ``leaderboard build`` keeps its verifications, inside its output directory (the
#: builder's, never the submitters').
CACHE_DIR = "verifications"
#: The board's statistics and figures, kept in the cache directory under their inputs.
STATISTICS = "statistics.json"


def _cache_read(cache: Path | None, digest: str, key: dict) -> dict | None:
    """The cached verdict on the archive of sha256 ``digest`` under ``key`` — its entries
    and each seed's tensor digest (None where a cache file predates them), or the one-line
    reason it was rejected — or None (absent, another protocol, or not parseable: then it is
    measured anew)."""
    import json

    if cache is None:
        return None
    path = cache / f"{digest}.json"
    try:
        data = json.loads(path.read_text())
        if data["key"] != key or data["archive"] != digest:
            return None
        if "rejected" in data:
            return {"rejected": " ".join(str(data["rejected"]).split())}
        entries = [_entry_from_json(e) for e in data["entries"]]
        tensors = data.get("tensors")
        return {"entries": entries, "tensors": None if tensors is None else list(map(str, tensors))}
    except (OSError, ValueError, KeyError, TypeError, AttributeError):
        return None


def _cache_write(
    cache: Path | None,
    digest: str,
    key: dict,
    entries: list[Entry] | None = None,
    tensors: list[str] | None = None,
    rejected: str | None = None,
) -> None:
    """Keeps the verdict on an archive: its ``entries`` and ``tensors`` (accepted), or the
    one-line reason it was ``rejected``."""
    import json

    if cache is None:
        return
    cache.mkdir(parents=True, exist_ok=True)
    data: dict = {"key": key, "archive": digest}
    if rejected is not None:
        data["rejected"] = rejected
    else:
        data["tensors"] = tensors
        data["entries"] = [_entry_to_json(e) for e in entries or []]
    tmp = cache / f"{digest}.json.partial"
    tmp.write_text(json.dumps(data, indent=1) + "\n")
    tmp.replace(cache / f"{digest}.json")


def _remembered(exc: BaseException) -> bool:
    """Whether a rejection is cached: every verdict on the archive is (a ``time budget`` one
    too: ``--no-cache`` retries it), but not a failure of the builder's host (OSError,
    MemoryError, a simulator that does not import), nor an ``agent`` rejection, which depends
    on the agents installed where the board is built and needs no episode to check again."""
    if isinstance(exc, OSError | MemoryError | ImportError):
        return False
    return not (isinstance(exc, SubmissionError) and str(exc).startswith("agent:"))


def _entry_to_json(e: Entry) -> dict:
    d = dict(e.__dict__)
    d["claimed"], d["verified"] = e.claimed.tolist(), e.verified.tolist()
    return d


def _entry_from_json(d: dict) -> Entry:
    d = dict(d)
    d["claimed"] = np.asarray(d["claimed"], dtype=float)
    d["verified"] = np.asarray(d["verified"], dtype=float)
    entry = Entry(**d)
    if not (np.isfinite(entry.verified).all() and len(entry.verified) == len(entry.walks)):
        raise ValueError("not a verification")
    return entry


def _tensor_digests(path: Path) -> list[str]:
    """Each seed's tensor digest, read from the archive under the verifier's bounds (for a
    cached verification written before the digests were kept)."""
    submission, blobs = read_archive(path)
    return [tensor_digest(blobs[s["weights"]], s["weights"]) for s in submission["seeds"]]


def load_entries(
    directory: Path,
    episodes: int = BOARD_EPISODES,
    robustness: bool = False,
    time_budget: float | None = None,
    cache: Path | None = None,
) -> tuple[list[Entry], list[str]]:
    """Entries of every submission in ``directory`` (one per table env it is measured on)
    and one line per rejected archive; with ``robustness`` the claimed grids are re-run.

    Archives are taken in the order they entered the repository (:func:`arrivals`): of two
    that hold the same weights (tensors), the one that came first stays and the later is
    rejected, whatever the names, descriptions or claims — before any episode of it runs
    (:func:`verify.precheck`: every check that needs no env, then the copy). With ``cache``
    (a directory) the verdict on an archive, accepted or rejected, is kept there under its
    sha256 and the protocol (:func:`verify.protocol_key`) and not measured again while both
    are unchanged (:func:`_remembered`: which rejections are)."""
    from bipedbench.leaderboard.verify import protocol_key

    entries: list[Entry] = []
    rejected: list[str] = []
    archives: dict[str, str] = {}  # sha256 of an archive → its file
    weights: dict[str, str] = {}  # tensor digest of a seed's weights → its archive
    options = {} if time_budget is None else {"time_budget": time_budget}
    key = protocol_key(episodes, robustness)

    def original(hashes: list[str]) -> None:
        again = [weights[h] for h in hashes if h in weights]
        if again:
            raise SubmissionError(
                f"seeds: holds weights of {again[0]}, which entered the board first"
            )

    for arrival in arrivals(directory):
        path = arrival.path
        try:
            if path.stat().st_size > MAX_ARCHIVE:
                raise SubmissionError(f"size: archive exceeds {MAX_ARCHIVE} bytes")
            digest = sha256(path.read_bytes())
            if digest in archives:
                rejected.append(f"{path.name}: identical to {archives[digest]} (listed once)")
                continue
            archives[digest] = path.name
            cached = _cache_read(cache, digest, key)
            if cached is not None and "rejected" in cached:
                rejected.append(f"{path.name}: {cached['rejected']}")
                continue
            if cached is not None:
                found, hashes = cached["entries"], cached["tensors"]
                for e in found:
                    e.file, e.date = path.name, arrival.date
                if hashes is None:  # a cache file from before the digests were kept
                    hashes = _tensor_digests(path)
                    _cache_write(cache, digest, key, tensors=hashes, entries=found)
                original(hashes)
            else:
                found, hashes = _verify(path, digest, key, cache, episodes, robustness,
                                        arrival.date, original, options)  # fmt: skip
        except Exception as exc:  # any failure of any archive rejects that archive only
            rejected.append(f"{path.name}: {one_line(exc)}")
            continue
        weights.update({h: path.name for h in hashes})
        entries += found
    return entries, rejected


def _verify(
    path: Path,
    digest: str,
    key: dict,
    cache: Path | None,
    episodes: int,
    robustness: bool,
    date: str,
    original: Callable[[list[str]], None],
    options: dict,
) -> tuple[list[Entry], list[str]]:
    """An archive not in the cache: prechecked, refused if ``original`` finds its weights
    on the board already (not cached: that depends on the board), then measured; the
    verdict is cached."""
    from bipedbench.leaderboard.verify import measure, precheck

    def remember(exc: BaseException) -> None:
        if _remembered(exc):
            _cache_write(cache, digest, key, rejected=one_line(exc))

    deadline = time.monotonic() + ARCHIVE_TIME_BUDGET
    try:
        checked = precheck(path, episodes)
    except Exception as exc:
        remember(exc)
        raise
    original(checked.weights)
    try:
        result = measure(checked, episodes, robustness=robustness, archive_deadline=deadline,
                         **options)  # fmt: skip
    except Exception as exc:
        remember(exc)
        raise
    found = _entries(path, result, robustness, date)
    _cache_write(cache, digest, key, tensors=checked.weights, entries=found)
    return found, checked.weights


def _entries(path: Path, result: Verified, robustness: bool, date: str) -> list[Entry]:
    sub = result.submission
    seeds = sub["seeds"]
    claims = result.robustness if robustness else {
        k: float(v["score"]) for k, v in result.robustness_claims.items()}  # fmt: skip
    walls = [s["wall_time"] for s in seeds if s["wall_time"]]
    hw = sub["hardware"]
    hardware = ", ".join(str(hw[k]) for k in ("machine", "device") if hw.get(k)) or "—"
    if hw.get("threads") == "auto":  # archives of earlier releases (submit resolves it now)
        hardware += ", threads: auto"
    elif hw.get("threads"):
        hardware += f", {hw['threads']} thread(s)"
    out = []
    for table_id, scores in result.scores.items():
        out.append(
            Entry(
                file=path.name,
                env_id=table_id,
                trained_on=result.trained_on,
                env_kwargs=result.kwargs,
                agent=sub["agent"]["name"],
                reward=sub["reward"],
                description=sub["method"].get("description", ""),
                steps=sub["steps"],
                claimed=np.array([s["best_return"] for s in seeds]),
                verified=np.array([scores[s["seed"]].mean_return for s in seeds]),
                walks=[scores[s["seed"]].walks_fraction for s in seeds],
                lengths=[scores[s["seed"]].mean_length for s in seeds],
                robustness=[claims[s["seed"]] for s in seeds if s["seed"] in claims],
                robustness_rerun=robustness,
                robustness_suites=[suite_of(s["robustness"]) for s in seeds if s["seed"] in claims],
                wall_time=float(np.mean(walls)) if walls else None,
                hardware=hardware,
                date=date,
            )
        )
    return out


class _Memo:
    """The board's statistics and figures, kept in the cache directory (:data:`STATISTICS`)
    under the sha256 of their inputs, so a build recomputes only the tables that changed.
    A file that does not parse is ignored; what a build does not use is dropped."""

    VERSION = 1  # bumped when what a statistic or figure computes changes

    def __init__(self, cache: Path | None) -> None:
        import json

        self.path = None if cache is None else cache / STATISTICS
        self.old: dict[str, object] = {}
        self.new: dict[str, object] = {}
        try:
            data = json.loads(self.path.read_text())  # type: ignore[union-attr]
            if data["version"] == self.VERSION and isinstance(data["results"], dict):
                self.old = data["results"]
        except (AttributeError, OSError, ValueError, KeyError, TypeError):
            pass

    @staticmethod
    def key(inputs: object) -> str:
        import json

        return sha256(json.dumps(inputs, sort_keys=True).encode())

    def get(self, inputs: object) -> object:
        """The value kept for ``inputs`` (kept again by this build), or None."""
        key = self.key(inputs)
        if key in self.old:
            self.new[key] = self.old[key]
        return self.old.get(key)

    def put(self, inputs: object, value: object) -> object:
        self.new[self.key(inputs)] = value
        return value

    def save(self) -> None:
        import json

        if self.path is None:
            return
        self.path.parent.mkdir(parents=True, exist_ok=True)
        tmp = self.path.with_suffix(".partial")
        tmp.write_text(json.dumps({"version": self.VERSION, "results": self.new}) + "\n")
        tmp.replace(self.path)


@functools.cache
def _versions(*packages: str) -> list[str]:
    from importlib.metadata import version

    return [f"{p} {version(p)}" for p in packages]


def _interval_estimates(
    memo: _Memo, scores: dict[str, np.ndarray], reference: float
) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]]:
    """:func:`_rliable` of a table, from ``memo`` when its scores (in their order: the
    bootstrap draws for each method in turn) and reference are the same."""
    inputs = ["interval estimates", _versions("rliable", "numpy"), reference,
              [[k, v.tolist()] for k, v in scores.items()]]  # fmt: skip
    kept = memo.get(inputs)
    try:
        point = {k: np.asarray(kept[k]["point"], dtype=float) for k in scores}  # type: ignore[index]
        ci = {k: np.asarray(kept[k]["ci"], dtype=float) for k in scores}  # type: ignore[index]
        if all(point[k].shape == (3,) and ci[k].shape == (2, 3) for k in scores):
            return point, ci
    except (TypeError, KeyError, ValueError):
        pass
    point, ci = _rliable(scores, reference)
    memo.put(inputs, {k: {"point": point[k].tolist(), "ci": ci[k].tolist()} for k in scores})
    return point, ci


def _figure(memo: _Memo, path: Path, inputs: object, draw: Callable[[Path], None]) -> None:
    """Draws the figure at ``path`` unless it holds what this build would draw: the same
    inputs and the bytes the build that drew it wrote."""
    inputs = ["figure", path.name, _versions("matplotlib"), inputs]
    kept = memo.get(inputs)
    if kept is not None and path.is_file() and sha256(path.read_bytes()) == kept:
        return
    draw(path)
    memo.put(inputs, sha256(path.read_bytes()))


def _rliable(scores: dict[str, np.ndarray], reference: float):
    """IQM with 95 % CI, median and optimality gap per method (rliable; scores per seed)."""
    from rliable import library as rly
    from rliable import metrics

    normalised = {k: (v / reference).reshape(-1, 1) for k, v in scores.items()}

    def aggregates(x: np.ndarray) -> np.ndarray:
        return np.array(
            [
                metrics.aggregate_iqm(x),
                metrics.aggregate_median(x),
                metrics.aggregate_optimality_gap(x),
            ]
        )

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", FutureWarning)
        point, ci = rly.get_interval_estimates(
            normalised, aggregates, reps=2000, random_state=np.random.RandomState(0)
        )
    return point, ci


def _probability_of_improvement(memo: _Memo, x: np.ndarray, y: np.ndarray) -> float:
    """P(X > Y) over seeds (ties count half): rliable's probability of improvement."""
    inputs = ["probability of improvement", _versions("rliable"), x.tolist(), y.tolist()]
    kept = memo.get(inputs)
    if isinstance(kept, float):
        return kept
    from rliable import metrics

    p = float(metrics.probability_of_improvement(x.reshape(-1, 1), y.reshape(-1, 1)))
    return float(memo.put(inputs, p))  # type: ignore[arg-type]


HEADER = ["method", "trained on", "seeds", "board return: IQM [95 % CI]", "mean ± SD",
          "optimality gap", "P(> TD3)", "walking episodes", "episode length",
          "highest test return (claimed)", "robustness", "steps (claimed)",
          "wall time (claimed)", "hardware (claimed)", "date"]  # fmt: skip
#: Columns the verifier does not measure: italic in Markdown, styled apart in HTML.
CLAIMED = {"highest test return (claimed)", "steps (claimed)", "wall time (claimed)",
           "hardware (claimed)"}  # fmt: skip


def build(
    directory: Path,
    out: Path,
    episodes: int = BOARD_EPISODES,
    robustness: bool = False,
    time_budget: float | None = None,
    use_cache: bool = True,
) -> Path:
    """Writes LEADERBOARD.md, index.html and the figures into ``out``; with ``robustness``
    the claimed robustness grids are re-run (slow) and the column says so. Verifications
    are cached in ``out/verifications`` (``use_cache=False``: every archive is measured
    anew, and the cache rewritten)."""
    cache = out / CACHE_DIR
    if not use_cache and cache.is_dir():
        import shutil

        shutil.rmtree(cache)
    entries, rejected = load_entries(directory, episodes, robustness, time_budget, cache)
    out.mkdir(parents=True, exist_ok=True)
    memo = _Memo(cache)
    tables: dict[str, list[Entry]] = {}
    for e in entries:
        tables.setdefault(e.table, []).append(e)
    note = _method_note(episodes)
    md = ["# bipedbench leaderboard", "", _md(note), ""]
    html_parts = [f"<h1>bipedbench leaderboard</h1><p>{html.escape(note)}</p>"]
    figure_rows: list[tuple[str, str, float, float, float]] = []
    for table, rows in sorted(tables.items()):
        reference = max(float(np.max(e.verified)) for e in rows) or 1.0
        point, ci = _interval_estimates(memo, {_key(e): e.verified for e in rows}, reference)
        rows.sort(key=lambda e: -point[_key(e)][0])
        td3 = next((e for e in rows if e.agent == "td3" and e.trained_on == e.env_id), None)
        body = []
        for e in rows:
            p, c = point[_key(e)] * reference, ci[_key(e)] * reference
            better = (
                "—"
                if td3 is None or td3 is e
                else f"{_probability_of_improvement(memo, e.verified, td3.verified):.2f}"
            )
            walks = [w for w in e.walks if not math.isnan(w)]
            wall = "—" if e.wall_time is None else f"{e.wall_time / 60:.0f} min"
            trained = "this env" if e.trained_on == e.env_id else e.trained_on.split("-")[-1]
            body.append([
                e.label, trained, str(len(e.verified)),
                f"{p[0]:.1f} [{c[0, 0]:.1f}, {c[1, 0]:.1f}]", _mean_sd(e.verified),
                f"{point[_key(e)][2]:.3f}", better,
                f"{np.mean(walks):.0%}" if walks else "—", f"{np.mean(e.lengths):.0f}",
                _mean_sd(e.claimed), _robustness(e), f"{e.steps:,}", wall, e.hardware, e.date,
            ])  # fmt: skip
            figure_rows.append((table, e.label, p[0], c[0, 0], c[1, 0]))
        ref_row = _paper_row(table)
        md += [f"## {_md(table)}", "", _md_table(HEADER, body, ref_row), ""]
        html_parts.append(f"<h2>{html.escape(table)}</h2>" + _html_table(HEADER, body, ref_row))
    if not tables:
        md += ["No verified submission yet.", ""]
        html_parts.append("<p>No verified submission yet.</p>")
    if rejected:
        md += ["## Rejected", "", *(f"- {_md(line)}" for line in rejected), ""]
        html_parts.append("<h2>Rejected</h2><ul>" + "".join(
            f"<li>{html.escape(r)}</li>" for r in rejected) + "</ul>")  # fmt: skip
    if figure_rows:
        _figure(memo, out / "interval_estimates.png", figure_rows,
                lambda path: _interval_figure(figure_rows, path))  # fmt: skip
        profiles = [[t, [[e.label, e.verified.tolist()] for e in rows]]
                    for t, rows in sorted(tables.items())]  # fmt: skip
        _figure(memo, out / "performance_profiles.png", profiles,
                lambda path: _profile_figure(tables, path))  # fmt: skip
        md += ["![IQM with 95 % CIs](interval_estimates.png)", ""]
        md += ["![Performance profiles](performance_profiles.png)", ""]
        html_parts.append('<img src="interval_estimates.png" alt="IQM with 95 % CIs">')
        html_parts.append('<img src="performance_profiles.png" alt="Performance profiles">')
    (out / "LEADERBOARD.md").write_text("\n".join(md))
    page = (
        "<!doctype html><html><head><meta charset='utf-8'><title>bipedbench leaderboard</title>"
        f"<style>{_CSS}</style></head><body>{''.join(html_parts)}</body></html>\n"
    )
    (out / "index.html").write_text(page)
    memo.save()
    return out / "LEADERBOARD.md"


def _key(e: Entry) -> str:
    return f"{e.file} @ {e.env_id}"


def _method_note(episodes: int) -> str:
    return (
        "Verified entries only. Measured by the verifier: each seed's best policy on "
        f"{episodes} deterministic episodes of Σ r^d, episode i reset with seed "
        f"{BOARD_SEED} + i for every entry (the board return); tables rank by its IQM over "
        "seeds with a 95 % stratified-bootstrap CI (rliable); the optimality gap is "
        "normalised by the table's best seed; walking episodes and episode length are "
        "measured on the same episodes (the robot's walking verdict). Claimed, never "
        "re-measured (italic): the paper's statistic (the highest 10-episode test return "
        "seen during training, a best-of-many maximum that is biased upward; checked only to "
        "be reachable by the policy), steps, wall time and hardware. One table per "
        "evaluation env: scores from different simulators are never compared; a submission "
        "appears in every env version it is valid for, with the version it trained on. "
        "Robustness: the mean `bipedbench robustness` score (retained return over a "
        "perturbation grid on both simulators, in [0, 1]) of the seeds whose claim records "
        "its grid, with the suite the grid is (scores on different suites are not "
        "comparable): 'claimed' as submitted, 're-run' when the board was built with "
        "--robustness, which re-measures every claimed grid and rejects a claim off by "
        "> 0.02."
    )


_CSS = (
    "body{font-family:sans-serif;margin:2em;max-width:90em}table{border-collapse:collapse;"
    "margin:1em 0}td,th{border:1px solid #bbb;padding:.3em .6em;text-align:right}"
    "td:first-child,th:first-child{text-align:left}tr.reference{color:#666;font-style:italic}"
    "td.claimed,th.claimed{color:#666;font-style:italic;background:#f6f6f6}"
)


def _robustness(e: Entry) -> str:
    if not e.robustness:
        return "—"
    suites = sorted(set(e.robustness_suites))
    if len(suites) > 1:  # scores on different grids are not averaged
        return f"— (seeds on different suites: {', '.join(suites)})"
    mean = float(np.mean(e.robustness))
    how = "re-run" if e.robustness_rerun else "claimed"
    return f"{mean:.3f} ({len(e.robustness)}/{len(e.claimed)} seeds, {suites[0]}, {how})"


def _mean_sd(x: np.ndarray) -> str:
    return f"{x.mean():.1f} ± {x.std():.1f}" if len(x) > 1 else f"{x.mean():.1f}"


def _paper_row(table: str) -> list[str] | None:
    """The paper's figures as a labelled reference row, on Roboschool's Walker2d (PyBullet)."""
    # The paper's env: Roboschool's walker on PyBullet with the paper's joint ranges (no kwargs).
    if not table.startswith("bipedbench/Walker2d-pybullet-") or "(" in table:
        return None
    ref = paper.REWARD_TABLE["walker2d"]["atd3_rnn_gait"]
    row = ["—"] * len(HEADER)
    row[0], row[2] = "paper: ATD3_RNN + r^d + r̂^g (reported in the paper, not verified)", "5"
    row[HEADER.index("highest test return (claimed)")] = f"{ref[0]:.2f} ± {ref[1]:.2f}"
    return row


def _md(text: str) -> str:
    """A Markdown-safe table cell or line: HTML escaped, ``|`` escaped, one line."""
    return html.escape(" ".join(str(text).split()), quote=False).replace("|", "\\|")


def _md_table(header: list[str], rows: list[list[str]], reference: list[str] | None) -> str:
    def cells(row: list[str]) -> list[str]:
        return [f"*{_md(c)}*" if h in CLAIMED and c != "—" else _md(c)
                for h, c in zip(header, row, strict=True)]  # fmt: skip

    lines = ["| " + " | ".join(_md(h) for h in header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(cells(r)) + " |" for r in rows]
    if reference:
        lines.append("| " + " | ".join(_md(c) for c in reference) + " |")
    return "\n".join(lines)


def _html_table(header: list[str], rows: list[list[str]], reference: list[str] | None) -> str:
    def cls(h: str) -> str:
        return " class='claimed'" if h in CLAIMED else ""

    head = "".join(f"<th{cls(h)}>{html.escape(h)}</th>" for h in header)
    body = "".join(
        "<tr>" + "".join(f"<td{cls(h)}>{html.escape(c)}</td>" for h, c in
                         zip(header, r, strict=True)) + "</tr>" for r in rows
    )  # fmt: skip
    if reference:
        body += "<tr class='reference'>" + "".join(
            f"<td>{html.escape(c)}</td>" for c in reference) + "</tr>"  # fmt: skip
    return f"<table><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>"


def _interval_figure(rows: list[tuple[str, str, float, float, float]], path: Path) -> None:
    from bipedbench.figures import pyplot as _pyplot
    from bipedbench.figures import save as _save

    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(11, 1.2 + 0.45 * len(rows)))

    def short(text: str, n: int) -> str:
        return text if len(text) <= n else text[: n - 1] + "…"

    labels = [f"{short(label, 40)} · {short(table.removeprefix('bipedbench/'), 40)}"
              for table, label, *_ in rows]  # fmt: skip
    for i, (_, _, p, lo, hi) in enumerate(rows):
        ax.plot([lo, hi], [i, i], lw=6, alpha=0.4, color="tab:blue")
        ax.plot([p], [i], "o", color="tab:blue")
    ax.set_yticks(range(len(rows)), labels, fontsize=8)
    ax.set_xlabel("IQM of the board return over seeds (95 % CI)")
    ax.grid(axis="x", alpha=0.3)
    if not all(math.isfinite(p) for _, _, p, _, _ in rows):
        ax.set_title("(some entries have no finite IQM)")
    _save(fig, path)


def _profile_figure(tables: dict[str, list[Entry]], path: Path) -> None:
    """Performance profiles (rliable): the fraction of a method's seeds whose re-evaluated
    return, normalised by the table's best seed, exceeds τ; one panel per table."""
    from rliable import library as rly

    from bipedbench.figures import pyplot as _pyplot
    from bipedbench.figures import save as _save

    plt = _pyplot()
    fig, axes = plt.subplots(1, len(tables), figsize=(6 * len(tables), 3.6), squeeze=False)
    taus = np.linspace(0.0, 1.05, 106)
    for ax, (table, rows) in zip(axes[0], sorted(tables.items()), strict=True):
        best = max(float(np.max(e.verified)) for e in rows) or 1.0
        # rliable's score distribution, the point estimate of create_performance_profile,
        # without its 2000-replicate bootstrap: the figure draws no bands.
        profiles = {e.label: rly.score_distributions(e.verified / best, taus) for e in rows}
        for label, profile in profiles.items():
            ax.plot(taus, profile, label=label if len(label) <= 40 else label[:39] + "…")
        ax.set_title(table.removeprefix("bipedbench/"), fontsize=9)
        ax.set_xlabel("normalised return τ")
        ax.set_ylabel("fraction of seeds > τ")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    _save(fig, path)
