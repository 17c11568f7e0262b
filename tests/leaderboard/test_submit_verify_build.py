"""Leaderboard submissions: a round trip, and every tampered archive rejected by its check."""

from __future__ import annotations

import json
import pickle
import zipfile
from pathlib import Path

import pytest
import torch
from safetensors.torch import load as load_st
from safetensors.torch import save as save_st
from typer.testing import CliRunner

from bipedbench.cli import app
from bipedbench.leaderboard import archive as archive_module
from bipedbench.leaderboard.submit import make_submission
from bipedbench.leaderboard.verify import verify
from tests.conftest import train
from tests.leaderboard.conftest import rewrite

runner = CliRunner()


def claimed_robustness(archive: Path) -> float:
    """The score `bipedbench robustness` wrote for seed 1 of the archive's runs."""
    path = archive.parent / "s1" / "robustness" / "robustness.json"
    return json.loads(path.read_text())["score"]


def test_round_trip_train_submit_verify(archive):
    result = runner.invoke(app, ["leaderboard", "verify", str(archive)])
    assert result.exit_code == 0, result.output
    assert "verified" in result.output and "board return over 100 episodes: s0" in result.output
    assert "Walker2d-mujoco-v2 (trained here)" in result.output
    assert "Walker2d-mujoco-v1, board return" in result.output, "v1 is a table of v2's too"
    with zipfile.ZipFile(archive) as zf:
        assert sorted(zf.namelist()) == [
            "seed0.safetensors",
            "seed1.safetensors",
            "submission.json",
        ]
        sub = json.loads(zf.read("submission.json"))
    assert sub["env"]["id"] == "bipedbench/Walker2d-mujoco-v2" and sub["reward"] == "paper"
    assert [s["seed"] for s in sub["seeds"]] == [0, 1]
    assert sub["seeds"][0]["best_return"] == max(r for _, r in sub["seeds"][0]["evaluations"])
    assert sub["seeds"][0]["robustness"] is None
    claim = sub["seeds"][1]["robustness"]
    assert claim == {"score": claimed_robustness(archive), "suite": claim["suite"], "episodes": 1,
                     "grid": {"friction_scale": [0.5]}, "backends": ["mujoco", "pybullet"],
                     "seed": 1}  # fmt: skip


def _tensor_edit(change):
    def edit(files):
        tensors = load_st(files["seed0.safetensors"])
        change(tensors)
        files["seed0.safetensors"] = save_st(tensors)

    return edit


def _inflate(sub):
    """A claim 500 higher, its curve and final return rewritten to agree (consistent)."""
    seed = sub["seeds"][0]
    for point in seed["evaluations"]:
        if point[0] == seed["best_step"]:
            point[1] += 500.0
    seed["best_return"] += 500.0
    seed["final_return"] = seed["evaluations"][-1][1]


def _zip_slip(src: Path, dst: Path) -> Path:
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w") as zout:
        for n in zin.namelist():
            zout.writestr(n, zin.read(n))
        zout.writestr("../evil.txt", b"x")
    return dst


def _first_key(tensors) -> str:
    return sorted(tensors)[0]


def _nudged(files):
    """Every seed's weights nudged by 1e-6: another archive's weights (a copy of the honest
    one's would be refused as a copy before it is measured), the same policy."""
    for name, data in files.items():
        tensors = load_st(data)
        tensors[_first_key(tensors)].view(-1)[0] += 1e-6
        files[name] = save_st(tensors)


def _robust(sub):
    sub["seeds"][1]["robustness"]["score"] = 1.5


TAMPERED = {
    "robustness out of [0, 1]": (
        lambda src, dst: rewrite(src, dst, edit_json=_robust),
        "schema",
    ),
    "changed weight": (
        lambda src, dst: rewrite(
            src, dst, edit_files=_tensor_edit(lambda t: t[_first_key(t)].add_(1.0))
        ),
        "hashes: sha256 of seed0.safetensors",
    ),
    "inflated claim with rewritten hashes": (
        lambda src, dst: rewrite(src, dst, edit_json=_inflate),
        "re-evaluation: seed 0 claims",
    ),
    "a pickle inside": (
        lambda src, dst: rewrite(src, dst, extra={"model.pkl": pickle.dumps({"a": 1})}),
        "files: unexpected file 'model.pkl'",
    ),
    "zip-slip path": (_zip_slip, "paths: unsafe path '../evil.txt'"),
    "wrong tensor shape": (
        lambda src, dst: rewrite(
            src,
            dst,
            fix_hashes=True,
            edit_files=_tensor_edit(lambda t: t.__setitem__(_first_key(t), torch.zeros(3, 3))),
        ),
        "tensors: seed0.safetensors:",
    ),
    "NaN weights": (
        lambda src, dst: rewrite(
            src,
            dst,
            fix_hashes=True,
            edit_files=_tensor_edit(lambda t: t[_first_key(t)].fill_(float("nan"))),
        ),
        "holds NaN or inf",
    ),
    "unknown agent": (
        lambda src, dst: rewrite(src, dst, edit_json=lambda s: s["agent"].update(name="sac")),
        "agent: unknown agent 'sac'",
    ),
    "missing field": (
        lambda src, dst: rewrite(src, dst, edit_json=lambda s: s.pop("steps")),
        "schema: (top level): 'steps' is a required property",
    ),
    "another env version": (
        lambda src, dst: rewrite(
            src,
            dst,
            edit_json=lambda s: s["env"].update(id="bipedbench/Walker2d-mujoco-v9", version="v9"),
        ),
        "env: Walker2d has no version 'v9'",
    ),
}


@pytest.mark.parametrize("case", TAMPERED)
def test_tampered_archives_are_rejected_by_their_check(archive, tmp_path, case):
    make, message = TAMPERED[case]
    bad = make(archive, tmp_path / "bad.zip")
    result = runner.invoke(app, ["leaderboard", "verify", str(bad), "--episodes", "2"])
    assert result.exit_code == 1, result.output
    assert result.output.startswith("error: rejected: ")
    assert message in result.output, result.output


def test_oversized_files_are_rejected(archive, monkeypatch):
    monkeypatch.setattr(archive_module, "MAX_MEMBER", 100)
    with pytest.raises(ValueError, match=r"size: \S+ is \d+ bytes; the limit is 100"):
        verify(archive, episodes=2)


def test_submit_refuses_what_cannot_be_submitted(tmp_path):
    unfinished = train(tmp_path / "u", 0, steps=300)
    (unfinished / "summary.json").unlink()
    with pytest.raises(ValueError, match="has not finished"):
        make_submission([unfinished], tmp_path / "x.zip")
    finished = train(tmp_path / "f", 0)
    other = train(tmp_path / "o", 0, backend="pybullet")
    with pytest.raises(ValueError, match="one method on one env"):
        make_submission([finished, other], tmp_path / "x.zip")
    (finished / "best_policy.pt").unlink()
    with pytest.raises(ValueError, match=r"no best_policy\.pt"):
        make_submission([finished], tmp_path / "x.zip")
    assert not (tmp_path / "x.zip").exists()


def test_submit_add_to_extends_a_submission_with_new_seeds(archive, tmp_path):
    import shutil

    board = shutil.copy(archive, tmp_path / "method.zip")
    before = board.read_bytes()
    s2 = train(tmp_path / "s2", 2)
    again = train(tmp_path / "again", 1)
    result = runner.invoke(app, ["submit", str(again), "-o", str(board), "--add-to", str(board)])
    assert result.exit_code == 1 and "already has seed(s) [1]" in result.output
    other = train(tmp_path / "other", 3, backend="pybullet")
    result = runner.invoke(app, ["submit", str(other), "-o", str(board), "--add-to", str(board)])
    assert result.exit_code == 1 and "differ in env id" in result.output
    assert board.read_bytes() == before, "a refused extension leaves the submission as it was"

    result = runner.invoke(app, ["submit", str(s2), "-o", str(board), "--add-to", str(board)])
    assert result.exit_code == 0, result.output
    with zipfile.ZipFile(archive) as old, zipfile.ZipFile(board) as new:
        old_sub = json.loads(old.read("submission.json"))
        sub = json.loads(new.read("submission.json"))
        assert [s["seed"] for s in sub["seeds"]] == [0, 1, 2]
        assert sub["seeds"][:2] == old_sub["seeds"] and sub["method"] == old_sub["method"]
        for name in ("seed0.safetensors", "seed1.safetensors"):
            assert new.read(name) == old.read(name)
    result = runner.invoke(app, ["leaderboard", "verify", "--episodes", "2", str(board)])
    assert result.exit_code == 0, result.output
    assert "board return over 2 episodes" in result.output and "s2" in result.output


def _shift_robustness(sub):
    claim = sub["seeds"][1]["robustness"]
    claim["score"] = (claim["score"] + 0.5) % 1.0


def test_robustness_claims_are_re_run_on_request(archive, tmp_path):
    args = ["leaderboard", "verify", "--episodes", "2"]
    result = runner.invoke(app, [*args, str(archive), "--robustness"])
    assert result.exit_code == 0, result.output
    assert f"robustness re-run: s1 {claimed_robustness(archive):.3f}" in result.output
    shifted = rewrite(archive, tmp_path / "shifted.zip", edit_json=_shift_robustness)
    result = runner.invoke(app, [*args, str(shifted)])
    assert result.exit_code == 0, "without --robustness the claim is taken as claimed"
    result = runner.invoke(app, [*args, str(shifted), "--robustness"])
    assert result.exit_code == 1
    assert "rejected: robustness: seed 1 claims a robustness score of" in result.output
    unseeded = rewrite(archive, tmp_path / "unseeded.zip",
                       edit_json=lambda s: s["seeds"][1]["robustness"].pop("seed"))  # fmt: skip
    result = runner.invoke(app, [*args, str(unseeded), "--robustness"])
    assert result.exit_code == 1 and "claim does not record its seed" in result.output
    odd = rewrite(archive, tmp_path / "odd.zip", edit_json=lambda s: s["seeds"][1]["robustness"]
                  .update(grid={"gravity_scale": [2.0]}))  # fmt: skip
    result = runner.invoke(app, [*args, str(odd), "--robustness"])
    assert result.exit_code == 1 and "unknown perturbation 'gravity_scale'" in result.output


@pytest.fixture(scope="module")
def board(archive, tmp_path_factory):
    from bipedbench.leaderboard.build import build

    subs = tmp_path_factory.mktemp("subs")
    (subs / "td3.zip").write_bytes(archive.read_bytes())
    # rejected once measured: listed as such
    rewrite(archive, subs / "inflated.zip", edit_json=_inflate, edit_files=_nudged,
            fix_hashes=True)  # fmt: skip
    out = tmp_path_factory.mktemp("site")
    build(subs, out, episodes=2)
    return out


def test_build_lists_verified_entries_per_env_and_the_rejected(board, archive):
    text = (board / "LEADERBOARD.md").read_text()
    assert "## bipedbench/Walker2d-mujoco-v2" in text
    assert "| TD3 + r^d + r̂^g (t) | this env | 2 |" in text
    assert "## bipedbench/Walker2d-mujoco-v1" in text and "| TD3 + r^d + r̂^g (t) | v2 | 2 |" in text
    assert f"| {claimed_robustness(archive):.3f} (1/2 seeds, custom, claimed) |" in text
    assert "inflated.zip: re-evaluation: seed 0 claims" in text
    assert "paper: ATD3_RNN" not in text, "the paper's row belongs to the PyBullet Walker2d only"
    assert (board / "interval_estimates.png").stat().st_size > 5_000
    assert (board / "performance_profiles.png").stat().st_size > 5_000


def test_build_with_robustness_re_runs_the_claims(archive, tmp_path):
    from bipedbench.leaderboard.build import build

    (tmp_path / "subs").mkdir()
    (tmp_path / "subs" / "td3.zip").write_bytes(archive.read_bytes())
    rewrite(archive, tmp_path / "subs" / "shifted.zip", edit_json=_shift_robustness,
            edit_files=_nudged, fix_hashes=True)  # fmt: skip
    text = build(tmp_path / "subs", tmp_path / "site", episodes=2, robustness=True).read_text()
    assert f"| {claimed_robustness(archive):.3f} (1/2 seeds, custom, re-run) |" in text
    assert "shifted.zip: robustness: seed 1 claims a robustness score of" in text


def _chromium() -> str | None:
    import shutil

    return shutil.which("chromium") or shutil.which("chromium-browser")


@pytest.mark.skipif(
    _chromium() is None, reason="no chromium (apt-get install chromium; .ci/run does)"
)
def test_the_board_renders_in_headless_chromium(board, tmp_path):
    import subprocess

    flags = [
        _chromium(),
        "--headless=new",
        "--no-sandbox",
        "--disable-gpu",
        "--enable-logging=stderr",
    ]
    page = (board / "index.html").resolve().as_uri()
    dom = subprocess.run([*flags, "--dump-dom", page], capture_output=True, text=True, timeout=120)
    assert dom.returncode == 0, dom.stderr[-2000:]
    assert "<table>" in dom.stdout and "TD3 + r^d + r̂^g (t)" in dom.stdout
    assert "Rejected" in dom.stdout and "inflated.zip" in dom.stdout
    assert "Uncaught" not in dom.stderr and "CONSOLE" not in dom.stderr, dom.stderr[-2000:]
    shot = tmp_path / "board.png"
    done = subprocess.run([*flags, f"--screenshot={shot}", "--window-size=1400,900", page],
                          capture_output=True, text=True, timeout=120)  # fmt: skip
    assert done.returncode == 0 and shot.stat().st_size > 10_000, done.stderr[-2000:]


def test_the_robustness_column_names_the_suite_and_never_averages_across_suites():
    import numpy as np

    from bipedbench.experiments.robustness import SUITES, suite_of
    from bipedbench.leaderboard.build import Entry, _robustness

    assert suite_of({"grid": SUITES["standard-v1"]}) == "standard-v1"
    assert suite_of({"grid": {"mass_scale": [1.2]}}) == "custom"
    assert suite_of({"suite": "standard"}) == "standard-v2", "an old claim without its grid"
    entry = Entry(file="x.zip", env_id="e", trained_on="e", env_kwargs={}, agent="td3",
                  reward="rd", description="", steps=1, claimed=np.array([1.0, 1.0]),
                  verified=np.array([1.0, 1.0]), walks=[0.0, 0.0], lengths=[1.0, 1.0],
                  robustness=[0.5, 0.7], robustness_rerun=False,
                  robustness_suites=["standard-v2", "standard-v2"], wall_time=None,
                  hardware="x", date="")  # fmt: skip
    assert _robustness(entry) == "0.600 (2/2 seeds, standard-v2, claimed)"
    entry.robustness_suites = ["standard-v1", "standard-v2"]
    assert _robustness(entry) == "— (seeds on different suites: standard-v1, standard-v2)"
