"""Checkpoint and run-directory file I/O: tensors via ``torch.save``, metadata as JSON.

Nothing is pickled as an object: ``.pt`` files hold nested dicts of tensors and plain
numbers/strings and are read with ``torch.load(weights_only=True)``. Files are written to a
temporary name and renamed, so a killed process leaves the previous version intact.

Layout of a run directory::

    config.json            resolved run config, package versions, git commit
    evaluations.csv        one row per evaluation
    train.csv              one row per training episode
    checkpoints/latest.json  → the newest complete checkpoint
    checkpoints/step_<N>.pt / step_<N>.json
    best_policy.pt / best_policy.json   agent state at the best evaluation
    summary.json           written when the run has done all its steps
"""

from __future__ import annotations

import csv
import json
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import torch


class CheckpointError(ValueError):
    """A checkpoint or run-directory file is missing, corrupt or inconsistent."""


def atomic_write_bytes(path: Path, write: Any) -> None:
    """Calls ``write(tmp_path)`` then renames the temporary file onto ``path``."""
    tmp = path.with_name(f".{path.name}.tmp")
    write(tmp)
    os.replace(tmp, path)


def write_json(path: Path, data: Any) -> None:
    atomic_write_bytes(path, lambda tmp: tmp.write_text(json.dumps(data, indent=2) + "\n"))


def read_json(path: Path) -> Any:
    try:
        return json.loads(path.read_text())
    except FileNotFoundError:
        raise CheckpointError(f"{path} does not exist") from None
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise CheckpointError(f"{path} is not valid JSON: {exc}") from None


def save_tensors(path: Path, data: Mapping[str, Any]) -> None:
    atomic_write_bytes(path, lambda tmp: torch.save(dict(data), tmp))


def load_tensors(path: Path) -> dict[str, Any]:
    """Loads a ``.pt`` written by :func:`save_tensors` (tensors and plain values only)."""
    if not path.is_file():
        raise CheckpointError(f"{path} does not exist")
    if path.stat().st_size == 0:
        raise CheckpointError(f"{path} is empty (0 bytes): not a bipedbench checkpoint")
    try:
        data = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:  # torch raises many types for truncated/garbled files
        # torch's own message suggests weights_only=False, i.e. running the file's code:
        # bipedbench never does that, so say what is wrong instead.
        reason = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        if "Weights only load failed" in reason:
            reason = (
                "it holds something other than tensors and plain values, or is not a torch file"
            )
        raise CheckpointError(
            f"{path} is corrupt or not a bipedbench checkpoint ({reason}); it is never "
            "unpickled beyond tensors and plain values"
        ) from None
    if not isinstance(data, dict):
        raise CheckpointError(f"{path} does not hold a dict of tensors")
    return data


def save_checkpoint(run_dir: Path, step: int, tensors: Mapping[str, Any], meta: dict) -> None:
    """Writes ``step_<step>.pt/.json``, points ``latest.json`` at them, prunes older ones."""
    ckpt_dir = run_dir / "checkpoints"
    ckpt_dir.mkdir(exist_ok=True)
    stem = f"step_{step:010d}"
    save_tensors(ckpt_dir / f"{stem}.pt", tensors)
    write_json(ckpt_dir / f"{stem}.json", {**meta, "step": step, "tensors": f"{stem}.pt"})
    write_json(ckpt_dir / "latest.json", {"checkpoint": f"{stem}.json", "step": step})
    for old in ckpt_dir.glob("step_*"):
        if not old.name.startswith(stem):
            old.unlink(missing_ok=True)


def load_checkpoint(run_dir: Path) -> tuple[dict[str, Any], dict[str, Any]]:
    """(tensors, meta) of the newest complete checkpoint in ``run_dir``."""
    ckpt_dir = run_dir / "checkpoints"
    latest = read_json(ckpt_dir / "latest.json")
    try:
        meta = read_json(ckpt_dir / latest["checkpoint"])
        tensors = load_tensors(ckpt_dir / meta["tensors"])
    except (KeyError, TypeError) as exc:
        raise CheckpointError(f"{ckpt_dir}: malformed checkpoint metadata ({exc!r})") from None
    if meta.get("step") != latest.get("step"):
        raise CheckpointError(f"{ckpt_dir}: latest.json and {latest['checkpoint']} disagree")
    return tensors, meta


class CsvLog:
    """An append-only CSV whose header grows when a row brings new columns.

    A new column (e.g. a reward term that first appears late) rewrites the file once with
    the wider header; older rows get empty cells.
    """

    def __init__(self, path: Path, columns: list[str]) -> None:
        self.path = path
        self.columns = list(columns)
        if path.exists():
            with path.open(newline="") as f:
                header = next(csv.reader(f), None)
            if header:
                self.columns = header + [c for c in self.columns if c not in header]
                if self.columns != header:
                    self._rewrite(self.rows())
        else:
            self._rewrite([])

    def rows(self) -> list[dict[str, str]]:
        with self.path.open(newline="") as f:
            return list(csv.DictReader(f))

    def _rewrite(self, rows: list[dict[str, Any]]) -> None:
        def write(tmp: Path) -> None:
            with tmp.open("w", newline="") as f:
                writer = csv.DictWriter(f, self.columns, extrasaction="ignore")
                writer.writeheader()
                writer.writerows(rows)

        atomic_write_bytes(self.path, write)

    def append(self, row: Mapping[str, Any]) -> None:
        new = [k for k in row if k not in self.columns]
        if new:
            old_rows = self.rows()
            self.columns += new
            self._rewrite(old_rows)
        with self.path.open("a", newline="") as f:
            csv.DictWriter(f, self.columns, extrasaction="ignore").writerow(row)

    def truncate_after(self, step: int) -> None:
        """Drops rows with ``step`` > ``step`` (written after the checkpoint being resumed)."""
        self._rewrite([r for r in self.rows() if int(r["step"]) <= step])
