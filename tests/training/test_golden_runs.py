"""Golden runs: a short run of each agent on each simulator gives bit-identical ``train.csv``
and ``evaluations.csv`` to the committed golden files (timing columns aside). Written before
a restructuring of the trainer, so that long runs resume across it unchanged.

The files were written by ``python -m tests.training.test_golden_runs --write`` on the CPU named in
``tests/data/golden_runs/cpu.txt``. Another CPU may round float32 kernels differently and
drift; there the comparison allows a relative 1e-3 on the first rows only, and says so.
"""

from __future__ import annotations

import csv
import sys
from pathlib import Path

import pytest
from typer.testing import CliRunner

from bipedbench.training.provenance import cpu_fingerprint

GOLDEN = Path(__file__).resolve().parents[1] / "data" / "golden_runs"
AGENTS = ("td3", "atd3", "atd3_rnn")
BACKENDS = ("mujoco", "pybullet")
VOLATILE = {"steps_per_s", "wall_time", "threads"}
ARGS = ["--robot", "walker2d", "--steps", "600", "--start-steps", "300", "--eval-every", "300",
        "--eval-episodes", "1", "--threads", "1", "--no-progress", "--device", "cpu",
        "--seed", "3"]  # fmt: skip


cpu_model = cpu_fingerprint  # the fingerprint every run's config.json records


def _rows(path: Path) -> list[dict[str, str]]:
    with path.open(newline="") as f:
        return [{k: v for k, v in r.items() if k not in VOLATILE} for r in csv.DictReader(f)]


def _train(out: Path, agent: str, backend: str) -> Path:
    from bipedbench.cli import app

    result = CliRunner().invoke(app, ["run", "--agent", agent, "--backend", backend, *ARGS,
                                      "--out", str(out)])  # fmt: skip
    assert result.exit_code == 0, result.output
    return out


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("agent", AGENTS)
def test_a_short_run_is_its_golden_run(tmp_path, agent, backend):
    run = _train(tmp_path / "run", agent, backend)
    golden = GOLDEN / f"{agent}-{backend}"
    same_cpu = (GOLDEN / "cpu.txt").read_text().strip() == cpu_model()
    for name in ("train.csv", "evaluations.csv"):
        got, want = _rows(run / name), _rows(golden / name)
        assert len(got) == len(want) and list(got[0]) == list(want[0]), name
        if same_cpu:
            assert got == want, f"{name} differs from the golden run"
        else:  # another CPU's rounding: the start of the run only, to 1e-3
            for g, w in zip(got[:2], want[:2], strict=True):
                for k in w:
                    if w[k] and g[k] != w[k]:
                        assert float(g[k]) == pytest.approx(float(w[k]), rel=1e-3), (name, k)


def write() -> None:
    import tempfile

    GOLDEN.mkdir(parents=True, exist_ok=True)
    (GOLDEN / "cpu.txt").write_text(cpu_model() + "\n")
    for agent in AGENTS:
        for backend in BACKENDS:
            with tempfile.TemporaryDirectory() as tmp:
                run = _train(Path(tmp) / "run", agent, backend)
                (GOLDEN / f"{agent}-{backend}").mkdir(exist_ok=True)
                for name in ("train.csv", "evaluations.csv"):
                    data = (run / name).read_text()
                    (GOLDEN / f"{agent}-{backend}" / name).write_text(data)
            print(f"wrote {GOLDEN / f'{agent}-{backend}'}")


if __name__ == "__main__" and "--write" in sys.argv:
    write()
