"""The leaderboard tests' honest submission (two tiny seeds, one with a robustness claim),
from which the tampering tests build their hostile archives."""

from __future__ import annotations

import json
import zipfile
from pathlib import Path

import pytest
from typer.testing import CliRunner

from bipedbench.cli import app
from bipedbench.leaderboard.submit import sha256
from tests.conftest import train

runner = CliRunner()


@pytest.fixture(scope="module")
def archive(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("lb")
    runs = [train(root / f"s{seed}", seed) for seed in (0, 1)]
    # seed 1 has been through `bipedbench robustness` (its claim travels with it)
    (root / "tiny.toml").write_text("[perturbations]\nfriction_scale = [0.5]\n")
    args = ["robustness", str(runs[1]), "--suite", str(root / "tiny.toml"), "--episodes", "1"]
    result = runner.invoke(app, args)
    assert result.exit_code == 0, result.output
    out = root / "submission.zip"
    result = runner.invoke(app, ["submit", *map(str, runs), "-o", str(out), "--description", "t"])
    assert result.exit_code == 0, result.output
    return out


def rewrite(src: Path, dst: Path, edit_json=None, edit_files=None, extra=None, fix_hashes=False):
    """A copy of ``src`` with its JSON and/or files edited (optionally re-hashed)."""
    with zipfile.ZipFile(src) as zf:
        sub = json.loads(zf.read("submission.json"))
        files = {n: zf.read(n) for n in zf.namelist() if n != "submission.json"}
    if edit_files:
        edit_files(files)
    if edit_json:
        edit_json(sub)
    if fix_hashes:
        sub["files"] = {n: sha256(d) for n, d in files.items() if n.endswith(".safetensors")}
    with zipfile.ZipFile(dst, "w") as zf:
        zf.writestr("submission.json", json.dumps(sub))
        for n, d in files.items():
            zf.writestr(n, d)
        for n, d in (extra or {}).items():
            zf.writestr(n, d)
    return dst
