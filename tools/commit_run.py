"""Copy a finished run into the repository as the committed runs are kept: its config, curves
and summary, and its best actor alone as ``best_policy.safetensors`` (no checkpoints, no
replay buffer, nothing pickled).

    python tools/commit_run.py ~/runs/td3-s1 benchmarks/runs/atlas-pilot-v0/td3_rd-mujoco-s1

``bipedbench eval``, ``analyze``, ``robustness``, ``rollout`` and ``submit`` read such a
directory from a fresh clone.
"""

from __future__ import annotations

import argparse
import shutil
from pathlib import Path

from safetensors.torch import save_file

from bipedbench.training.runs import ACTOR_FILE, load_actor, load_policy

#: The files a committed run keeps beside its actor (those that exist are copied).
KEPT = ("config.json", "evaluations.csv", "train.csv", "summary.json", "best_policy.json",
        "gait_similarity.json", "q_error.csv")  # fmt: skip


def commit_run(source: Path, dest: Path) -> Path:
    """Writes ``dest`` from the finished run ``source``; returns the actor file."""
    if not (source / "summary.json").is_file():
        raise SystemExit(f"{source}: no summary.json (the run has not finished)")
    dest.mkdir(parents=True, exist_ok=True)
    for name in KEPT:
        if (source / name).is_file():
            shutil.copy2(source / name, dest / name)
    actor = load_policy(source, "best")[0]["actor"]
    save_file({k: v.detach().contiguous() for k, v in actor.items()}, str(dest / ACTOR_FILE))
    load_actor(dest / ACTOR_FILE)  # reads back
    return dest / ACTOR_FILE


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("source", type=Path, help="a finished run directory")
    parser.add_argument("dest", type=Path, help="where the committed copy goes")
    args = parser.parse_args()
    print(f"wrote {commit_run(args.source, args.dest)}")


if __name__ == "__main__":
    main()
