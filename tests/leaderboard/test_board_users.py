"""The board for its users and its maintainer (issues 34, 41): every run a user can make goes
through ``submit`` and ``verify`` with the CLI's defaults; a copy never displaces the
original; one archive has bounds; a rebuild measures only what changed, and a copy or a
rebuild of an unchanged board runs no env step."""

from __future__ import annotations

import json
import subprocess
import time
import zipfile
from pathlib import Path

import pytest
import torch
from safetensors.torch import load as load_st
from safetensors.torch import save as save_st
from typer.testing import CliRunner

from bipedbench.cli import app
from bipedbench.leaderboard import build as build_module
from bipedbench.leaderboard import verify as verify_module
from bipedbench.leaderboard.archive import SubmissionError, sha256
from bipedbench.leaderboard.build import load_entries
from bipedbench.leaderboard.verify import MAX_SEEDS, verify
from tests.leaderboard.conftest import rewrite

runner = CliRunner()
RUNS = Path(__file__).resolve().parents[2] / "benchmarks" / "runs"
EPISODES = 1  # board episodes in these tests (the protocol's 100: the main job's verify)


def _cli(*args: str) -> str:
    result = runner.invoke(app, list(args))
    assert result.exit_code == 0, result.output
    return result.output


def _submit_and_verify(runs: list[Path], tmp_path: Path, *verify_args: str) -> dict:
    """``bipedbench submit RUN... -o sub.zip`` then ``bipedbench leaderboard verify sub.zip``
    (its defaults unless told); the submission's JSON."""
    out = tmp_path / "sub.zip"
    _cli("submit", *map(str, runs), "-o", str(out))
    text = _cli("leaderboard", "verify", str(out), *verify_args)
    assert "verified" in text, text
    return json.loads(zipfile.ZipFile(out).read("submission.json"))


#: (robot, backend, env version or None for the latest): runs made with every default of
#: `bipedbench run` but a short budget (so --threads auto, the default).
USER_RUNS = [("walker2d", "mujoco", None), ("walker2d", "pybullet", "v1"),
             ("atlas", "mujoco", "v0"), ("atlas", "pybullet", None)]  # fmt: skip


@pytest.mark.parametrize(("robot", "backend", "version"), USER_RUNS)
def test_a_run_with_the_cli_defaults_submits_and_verifies(tmp_path, robot, backend, version):
    args = ["run", "--robot", robot, "--backend", backend, "--agent", "td3", "--steps", "300"]
    args += ["--no-progress", "--out", str(tmp_path / "run")]
    if version:
        args += ["--env-version", version]
    _cli(*args)
    saved = json.loads((tmp_path / "run" / "config.json").read_text())
    assert saved["threads"] == "auto", "the default, which submit used to write as is"
    # verify's 100 default episodes: the main job's test below
    sub = _submit_and_verify([tmp_path / "run"], tmp_path, "--episodes", "5")
    threads = sub["hardware"]["threads"]
    assert isinstance(threads, int) and threads >= 1, "the count the run used"
    assert sub["env"]["robot"] == robot and sub["env"]["backend"] == backend


def test_the_main_job_submits_and_verifies(tmp_path):
    """`bipedbench run --backend pybullet --agent atd3_rnn` (the README's main job) with every
    default but --steps, then submit and verify with theirs."""
    run = tmp_path / "main"
    _cli("run", "--backend", "pybullet", "--agent", "atd3_rnn", "--steps", "300",
         "--no-progress", "--out", str(run))  # fmt: skip
    sub = _submit_and_verify([run], tmp_path)
    assert sub["agent"]["name"] == "atd3_rnn" and sub["env"]["id"].endswith("pybullet-v2")


def test_explicit_threads_a_resumed_run_and_batched_seeds_submit_and_verify(tmp_path):
    base = ["--agent", "td3", "--hidden-sizes", "8,8", "--eval-episodes", "2", "--no-progress"]
    few = ("--episodes", "5")
    _cli("run", *base, "--threads", "1", "--steps", "300", "--out", str(tmp_path / "one"))
    assert _submit_and_verify([tmp_path / "one"], tmp_path, *few)["hardware"]["threads"] == 1
    # a run resumed to a larger budget
    _cli("run", *base, "--steps", "300", "--out", str(tmp_path / "resumed"))
    _cli("run", "--resume", str(tmp_path / "resumed"), "--steps", "450", "--no-progress")
    assert _submit_and_verify([tmp_path / "resumed"], tmp_path, *few)["steps"] == 450
    # seeds trained side by side in one process
    _cli("run", *base, "--seeds", "2", "--steps", "300", "--out", str(tmp_path / "batched"))
    runs = sorted(p.parent for p in (tmp_path / "batched").rglob("summary.json"))
    assert len(runs) == 2
    assert [s["seed"] for s in _submit_and_verify(runs, tmp_path, *few)["seeds"]] == [0, 1]


@pytest.mark.parametrize("run", ["atlas-pilot-v0/td3_rd-mujoco-s0", "paper-v1/atd3_rnn_gait/s0"])
def test_a_committed_run_with_only_its_actor_submits_and_verifies(tmp_path, run):
    """Committed runs keep best_policy.safetensors (no best_policy.pt): it is what is
    submitted. (Verified here on 3 board episodes per table; the 100 of the protocol are
    in RESULTS, "Leaderboard".)"""
    assert not (RUNS / run / "best_policy.pt").exists()
    sub = _submit_and_verify([RUNS / run], tmp_path, "--episodes", "3")
    actor = load_st(zipfile.ZipFile(tmp_path / "sub.zip").read(sub["seeds"][0]["weights"]))
    committed = load_st((RUNS / run / "best_policy.safetensors").read_bytes())
    assert actor.keys() == committed.keys()
    assert all(torch.equal(actor[k], committed[k]) for k in actor)


def test_an_archive_of_an_earlier_release_still_verifies(archive, tmp_path):
    """Before this release `submit` wrote the run's `--threads` as given: "auto"."""
    old = rewrite(archive, tmp_path / "old.zip",
                  edit_json=lambda j: j["hardware"].update(threads="auto"))  # fmt: skip
    verify(old, episodes=1)
    subs = tmp_path / "subs"
    subs.mkdir()
    (subs / "old.zip").write_bytes(old.read_bytes())
    (entry, _), _ = load_entries(subs, episodes=1)
    assert "threads: auto" in entry.hardware


def _git(cwd: Path, *args: str) -> None:
    subprocess.run(["git", "-c", "user.name=t", "-c", "user.email=t@t", *args], cwd=cwd,
                   check=True, capture_output=True)  # fmt: skip


def test_the_original_keeps_its_place_whatever_the_copy_is_called(archive, tmp_path):
    """The archive that entered the board's repository first stays; a later copy of its
    weights (another name that sorts first, another description, method name, claims) is
    rejected and names the original."""
    subs = tmp_path / "board" / "submissions"
    subs.mkdir(parents=True)
    _git(tmp_path / "board", "init", "-q")
    (subs / "z-original.zip").write_bytes(archive.read_bytes())
    _git(tmp_path / "board", "add", ".")
    _git(tmp_path / "board", "commit", "-q", "-m", "the original")

    def restyle(j):
        j["method"] = {"description": "my own method", "link": ""}
        j["agent"]["name"] = "td3"
        for s in j["seeds"]:
            s["wall_time"] = 1.0

    rewrite(archive, subs / "a-copy.zip", edit_json=restyle)
    time.sleep(1.1)  # a later commit
    _git(tmp_path / "board", "add", ".")
    _git(tmp_path / "board", "commit", "-q", "-m", "a copy")
    (subs / "0-pending.zip").write_bytes(
        rewrite(archive, tmp_path / "p.zip",
                edit_json=lambda j: j["method"].update(description="p")).read_bytes()
    )  # fmt: skip
    order = [a.path.name for a in build_module.arrivals(subs)]
    assert order == ["z-original.zip", "a-copy.zip", "0-pending.zip"]
    entries, rejected = load_entries(subs, episodes=1)
    assert {e.file for e in entries} == {"z-original.zip"}
    assert any(r.startswith("a-copy.zip: seeds: holds weights of z-original.zip") for r in rejected)
    assert any(r.startswith("0-pending.zip: seeds: holds weights of z-original.zip")
               for r in rejected)  # fmt: skip


def _with_seeds(archive: Path, dst: Path, n: int) -> Path:
    """The honest archive grown to ``n`` seeds, each with distinct weights."""

    def grow(files):
        base = load_st(files["seed0.safetensors"])
        for i in range(2, n):
            tensors = {k: v.clone() for k, v in base.items()}
            first = next(iter(tensors))
            tensors[first].view(-1)[0] += i * 1e-3
            files[f"seed{i}.safetensors"] = save_st(tensors)

    def seeds(j):
        for i in range(2, n):
            entry = dict(j["seeds"][0], seed=i, weights=f"seed{i}.safetensors", robustness=None)
            j["seeds"].append(entry)

    return rewrite(archive, dst, edit_json=seeds, edit_files=grow, fix_hashes=True)


def test_an_archive_over_its_bounds_is_rejected_before_any_episode(archive, tmp_path, monkeypatch):
    def no_episode(*args, **kwargs):
        raise AssertionError("an episode ran")

    monkeypatch.setattr(verify_module, "_measure", no_episode)
    many = _with_seeds(archive, tmp_path / "many.zip", MAX_SEEDS + 1)
    with pytest.raises(SubmissionError, match=f"bounds: {MAX_SEEDS + 1} seeds; an archive holds"):
        verify(many)
    ten = _with_seeds(archive, tmp_path / "ten.zip", MAX_SEEDS)
    with pytest.raises(SubmissionError, match="bounds: 10 seeds × 2 table env"):
        verify(ten, episodes=101)  # 10 × 2 × 101 episodes: over the cap of 2000
    result = runner.invoke(app, ["leaderboard", "verify", str(many)])
    assert result.exit_code != 0 and "11 seeds" in result.output


def test_the_archive_time_budget_bounds_all_its_measurements(archive):
    with pytest.raises(SubmissionError, match="ran past its total budget"):
        verify(archive, episodes=50, archive_budget=0.05)


def test_a_rebuild_measures_only_what_changed(archive, tmp_path, monkeypatch):
    subs, site = tmp_path / "subs", tmp_path / "site"
    subs.mkdir()
    (subs / "a.zip").write_bytes(archive.read_bytes())
    cache = site / build_module.CACHE_DIR
    calls = []
    real = verify_module.measure
    monkeypatch.setattr(verify_module, "measure", lambda c, *a, **k: calls.append([c.path]) or
                        real(c, *a, **k))  # fmt: skip

    def entries() -> list:
        return load_entries(subs, episodes=1, cache=cache)[0]

    cold = entries()
    assert len(list(cache.glob("*.json"))) == 1 and len(calls) == 1
    calls.clear()
    warm = entries()
    assert calls == [] and [vars(e) | {"claimed": 0, "verified": 0} for e in warm] == [
        vars(e) | {"claimed": 0, "verified": 0} for e in cold
    ]
    assert all((w.verified == c.verified).all() for w, c in zip(warm, cold, strict=True))
    # a new archive is measured, the cached one is not
    rewrite(archive, subs / "b.zip", edit_json=lambda j: j["method"].update(description="b"),
            edit_files=lambda f: f.update(_perturbed(f)), fix_hashes=True)  # fmt: skip
    entries()
    assert [Path(a[0]).name for a in calls] == ["b.zip"]
    # another protocol, a cache file that does not parse: measured anew
    calls.clear()
    monkeypatch.setattr(verify_module, "PROTOCOL_VERSION", verify_module.PROTOCOL_VERSION + 1)
    entries()
    assert sorted(Path(a[0]).name for a in calls) == ["a.zip", "b.zip"]
    calls.clear()
    next(cache.glob("*.json")).write_text("{not json")
    entries()
    assert len(calls) == 1
    # the command: warm by default, --no-cache measures everything
    calls.clear()
    _cli("leaderboard", "build", "--submissions", str(subs), "--out", str(site),
         "--episodes", "1")  # fmt: skip
    assert calls == []
    _cli("leaderboard", "build", "--submissions", str(subs), "--out", str(site),
         "--episodes", "1", "--no-cache")  # fmt: skip
    assert len(calls) == 2


def test_nothing_a_submitter_sends_is_a_cache_entry(archive, tmp_path):
    """The cache lives in the builder's output; a forged 'verification' beside the archives
    is not read."""
    subs, site = tmp_path / "subs", tmp_path / "site"
    subs.mkdir()
    (subs / "a.zip").write_bytes(archive.read_bytes())
    forged = {"key": verify_module.protocol_key(EPISODES), "entries": [], "weights": []}
    (subs / build_module.CACHE_DIR).mkdir()
    for name in ("a.zip.json", "verifications.json"):
        (subs / name).write_text(json.dumps(forged))
    entries, rejected = load_entries(subs, episodes=1, cache=site / "verifications")
    assert len(entries) == 2 and not rejected  # measured: the v2 and v1 tables


def _perturbed(files: dict[str, bytes]) -> dict[str, bytes]:
    """Every seed's weights nudged by 1e-6: other bytes (another entry), the same policy (so
    its claims still hold)."""
    out = {}
    for name, data in files.items():
        tensors = load_st(data)
        first = next(iter(tensors))
        tensors[first].view(-1)[0] += 1e-6
        out[name] = save_st(tensors)
    return out


# --- issue 41: a build costs what changed ---------------------------------------------------


def _env_steps(monkeypatch) -> list[int]:
    """A counter of every step of every bipedbench env (the real simulators underneath)."""
    from bipedbench.envs.biped_env import BipedEnv

    count, real = [0], BipedEnv.step

    def step(self, action):
        count[0] += 1
        return real(self, action)

    monkeypatch.setattr(BipedEnv, "step", step)
    return count


def _measured(monkeypatch) -> list[str]:
    """The archives the verifier measures (``verify.measure``), in order."""
    names, real = [], verify_module.measure

    def measure(checked, *args, **kwargs):
        names.append(checked.path.name)
        return real(checked, *args, **kwargs)

    monkeypatch.setattr(verify_module, "measure", measure)
    return names


def _resaved(files: dict[str, bytes]) -> dict[str, bytes]:
    """Every seed's tensors saved again with metadata: other bytes, the same tensors."""
    return {name: save_st(load_st(data), {"mine": "yes"}) for name, data in files.items()}


def _inflated(j: dict) -> None:
    """Seed 0 claims 500 more than its policy reaches (its curve agrees with the claim)."""
    seed = j["seeds"][0]
    for point in seed["evaluations"]:
        if point[0] == seed["best_step"]:
            point[1] += 500.0
    seed["best_return"] += 500.0
    seed["final_return"] = seed["evaluations"][-1][1]


def test_a_board_with_copies_builds_twice_and_the_second_build_steps_no_env(
    archive, tmp_path, monkeypatch
):
    """An honest archive, then a copy of its weights under another name and description, a
    copy of its tensors saved again (other bytes) and an archive rejected once measured: the
    copies are never measured, and a second build runs no env step, no statistic and no
    figure, and writes the same board."""
    steps, measured = _env_steps(monkeypatch), _measured(monkeypatch)
    board = tmp_path / "board"
    subs, site = board / "submissions", board / "site"
    subs.mkdir(parents=True)
    _git(board, "init", "-q")
    (subs / "original.zip").write_bytes(archive.read_bytes())
    _git(board, "add", ".")
    _git(board, "commit", "-q", "-m", "the original")
    rewrite(archive, subs / "a-copy.zip", edit_json=lambda j: j["method"].update(
        description="my own method"))  # fmt: skip
    rewrite(archive, subs / "b-resaved.zip", edit_files=lambda f: f.update(_resaved(f)),
            fix_hashes=True)  # fmt: skip
    rewrite(archive, subs / "c-inflated.zip", edit_json=_inflated,
            edit_files=lambda f: f.update(_perturbed(f)), fix_hashes=True)  # fmt: skip
    _git(board, "add", ".")
    _git(board, "commit", "-q", "-m", "three more")

    text = build_module.build(subs, site, episodes=EPISODES).read_text()
    assert measured == ["original.zip", "c-inflated.zip"] and steps[0] > 0
    for copy in ("a-copy.zip", "b-resaved.zip"):
        assert f"- {copy}: seeds: holds weights of original.zip, which entered the board" in text
    assert "- c-inflated.zip: re-evaluation: seed 0 claims" in text

    calls = {"rliable": 0, "figures": 0}

    def counting(name: str, real):
        def wrapper(*args, **kwargs):
            calls[name] += 1
            return real(*args, **kwargs)

        return wrapper

    monkeypatch.setattr(build_module, "_rliable", counting("rliable", build_module._rliable))
    for figure in ("_interval_figure", "_profile_figure"):
        monkeypatch.setattr(
            build_module, figure, counting("figures", getattr(build_module, figure))
        )
    steps[0], measured[:] = 0, []
    again = build_module.build(subs, site, episodes=EPISODES).read_text()
    assert (steps[0], measured, calls) == (0, [], {"rliable": 0, "figures": 0})
    assert again == text
    # a cached rejection that does not parse is measured anew, and the rest is not
    inflated = sha256((subs / "c-inflated.zip").read_bytes())
    (site / build_module.CACHE_DIR / f"{inflated}.json").write_text('{"key": ')
    assert build_module.build(subs, site, episodes=EPISODES).read_text() == text
    assert measured == ["c-inflated.zip"] and steps[0] > 0 and calls["rliable"] == 0


def test_a_copy_is_rejected_without_an_env_step_on_its_first_build(archive, tmp_path, monkeypatch):
    """A board of the original and its copy, built cold, takes the env steps of the original
    alone: the copy is refused before any episode of it runs."""
    steps, measured = _env_steps(monkeypatch), _measured(monkeypatch)
    alone, both = tmp_path / "alone", tmp_path / "both"
    alone.mkdir()
    (alone / "original.zip").write_bytes(archive.read_bytes())
    load_entries(alone, episodes=EPISODES, cache=tmp_path / "cache-alone")
    original = steps[0]
    both.mkdir()
    (both / "original.zip").write_bytes(archive.read_bytes())
    time.sleep(0.01)  # later: not committed, so after the original by modification time
    rewrite(archive, both / "a-copy.zip", edit_json=lambda j: j["method"].update(
        description="mine"))  # fmt: skip
    steps[0], measured[:] = 0, []
    entries, rejected = load_entries(both, episodes=EPISODES, cache=tmp_path / "cache-both")
    assert measured == ["original.zip"] and steps[0] == original > 0
    assert {e.file for e in entries} == {"original.zip"}
    assert rejected == ["a-copy.zip: seeds: holds weights of original.zip, which entered the "
                        "board first"]  # fmt: skip
    # a cached verification from before the tensor digests were kept still finds copies
    record = tmp_path / "cache-both" / f"{sha256(archive.read_bytes())}.json"
    old = json.loads(record.read_text())
    record.write_text(json.dumps({k: v for k, v in old.items() if k != "tensors"}))
    time.sleep(0.01)
    rewrite(archive, both / "b-resaved.zip", edit_files=lambda f: f.update(_resaved(f)),
            fix_hashes=True)  # fmt: skip
    steps[0], measured[:] = 0, []
    _, rejected = load_entries(both, episodes=EPISODES, cache=tmp_path / "cache-both")
    assert (steps[0], measured) == (0, [])
    assert [r.split(":")[0] for r in rejected] == ["a-copy.zip", "b-resaved.zip"]
    assert json.loads(record.read_text())["tensors"] == old["tensors"]


@pytest.mark.parametrize(
    ("exc", "kept"),
    [
        (SubmissionError("re-evaluation: seed 0 claims 2000.00"), True),
        (SubmissionError("time budget: seed 0 on bipedbench/Walker2d-mujoco-v2: …"), True),
        (RuntimeError("the verifier met a bug"), True),
        (SubmissionError("agent: unknown agent 'mine'"), False),
        (OSError("disk full"), False),
        (MemoryError(), False),
        (ModuleNotFoundError("No module named 'pybullet'"), False),
    ],
)
def test_a_rejection_is_remembered_unless_it_depends_on_the_builder(exc, kept):
    assert build_module._remembered(exc) is kept
