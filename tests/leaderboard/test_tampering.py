"""Hostile archives, each built at test time from an honest one: every one is rejected in one
line naming its check, within a small time and memory budget, and a board built from any mix
of good and bad archives lists the good ones and names the bad ones."""

from __future__ import annotations

import dataclasses
import json
import struct
import time
import tracemalloc
import zipfile
from pathlib import Path

import pytest
from safetensors.torch import load as load_st
from safetensors.torch import save as save_st

from bipedbench.leaderboard.archive import MAX_TOTAL, sha256
from bipedbench.leaderboard.build import build
from bipedbench.leaderboard.verify import verify
from tests.leaderboard.conftest import rewrite

EPISODES = 2


def _seed(sub, k=0):
    return sub["seeds"][k]


def _relabel(src: Path, dst: Path, old: int, new: int) -> Path:
    """Seed ``old`` renamed ``new`` (its weights file too), hashes rewritten: an honest-looking
    archive whose only change is the label."""

    def files(f):
        f[f"seed{new}.safetensors"] = f.pop(f"seed{old}.safetensors")

    def edit(sub):
        s = next(s for s in sub["seeds"] if s["seed"] == old)
        s["seed"], s["weights"] = new, f"seed{new}.safetensors"

    return rewrite(src, dst, edit_json=edit, edit_files=files, fix_hashes=True)


def _clone(files):
    files["seed1.safetensors"] = files["seed0.safetensors"]


def _clone_resaved(files):
    """seed0's tensors saved again with metadata: other bytes, the same tensors."""
    files["seed1.safetensors"] = save_st(load_st(files["seed0.safetensors"]), {"copy": "1"})


def _raw_json(src: Path, dst: Path, text_edit) -> Path:
    """A copy whose submission.json text is edited as text (what json.dumps cannot write)."""
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w") as zout:
        for n in zin.namelist():
            data = zin.read(n)
            zout.writestr(n, text_edit(data.decode()) if n == "submission.json" else data)
    return dst


def _with_members(src: Path, dst: Path, extra: list[tuple[str, bytes]], **kw) -> Path:
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w", **kw) as zout:
        for n in zin.namelist():
            zout.writestr(n, zin.read(n))
        for n, d in extra:
            zout.writestr(n, d)
    return dst


def _patch_central(src: Path, dst: Path, name: str, patch) -> Path:
    """A copy with ``name``'s central-directory entry (and local header) bytes patched:
    ``patch(buffer, central_offset, local_offset)``."""
    data = bytearray(src.read_bytes())
    with zipfile.ZipFile(src) as zf:
        info = zf.getinfo(name)
    central = data.find(b"PK\x01\x02")
    while central != -1:
        (n_len,) = struct.unpack_from("<H", data, central + 28)
        if bytes(data[central + 46 : central + 46 + n_len]).decode() == name:
            break
        central = data.find(b"PK\x01\x02", central + 4)
    patch(data, central, info.header_offset)
    dst.write_bytes(bytes(data))
    return dst


def _lie_size(declared: int):
    def patch(data, central, local):
        struct.pack_into("<I", data, central + 24, declared)
        struct.pack_into("<I", data, local + 22, declared)

    return patch


def _flag(bits: int):
    def patch(data, central, local):
        struct.pack_into("<H", data, central + 8, bits)
        struct.pack_into("<H", data, local + 6, bits)

    return patch


def _method(value: int):
    def patch(data, central, local):
        struct.pack_into("<H", data, central + 10, value)
        struct.pack_into("<H", data, local + 8, value)

    return patch


def _bad_local_name(data, central, local):
    data[local + 30] ^= 0x20  # the header's first name byte, case-flipped


def _corrupt_deflate(data, central, local):
    (n_len, x_len) = struct.unpack_from("<HH", data, local + 26)
    start = local + 30 + n_len + x_len
    for i in range(start + 10, start + 60):
        data[i] ^= 0xFF


def _bomb(src: Path, dst: Path, size: int, declared: int | None = None) -> Path:
    """seed0.safetensors replaced by ``size`` zero bytes, deflated (a few kB), optionally
    declared as ``declared`` bytes in both headers."""
    out = _with_members_replacing(src, dst, "seed0.safetensors", bytes(size))
    return _patch_central(out, dst, "seed0.safetensors", _lie_size(declared)) if declared else out


def _with_members_replacing(src: Path, dst: Path, name: str, data: bytes) -> Path:
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w", zipfile.ZIP_DEFLATED) as zout:
        for n in zin.namelist():
            zout.writestr(n, data if n == name else zin.read(n))
    return dst


def _agent(**changes):
    def edit(sub):
        sub["agent"]["config"].update(changes)

    return edit


def _rnn_window(window: int):
    def edit(sub):
        from bipedbench.agents.atd3_rnn import ATD3RNNConfig

        config = dataclasses.asdict(ATD3RNNConfig())
        sub["agent"] = {"name": "atd3_rnn", "config": {**config, "window": window}}

    return edit


# name → (make(src, dst), the one-line rejection it must produce)
CASES = {
    # the submitter sets the task
    "env kwarg max_episode_steps": (
        lambda s, d: rewrite(
            s, d, edit_json=lambda j: j["env"]["kwargs"].update(max_episode_steps=3000)
        ),
        "env: env kwarg 'max_episode_steps' is not part of any table",
    ),
    "env kwarg reward": (
        lambda s, d: rewrite(s, d, edit_json=lambda j: j["env"]["kwargs"].update(reward="paper")),
        "env: env kwarg 'reward' is not part of any table",
    ),
    "env kwarg max_episode_steps 1e9": (
        lambda s, d: rewrite(
            s, d, edit_json=lambda j: j["env"]["kwargs"].update(max_episode_steps=10**9)
        ),
        "env: env kwarg 'max_episode_steps'",
    ),
    # one policy posing as many seeds
    "cloned seed weights": (
        lambda s, d: rewrite(s, d, edit_files=_clone, fix_hashes=True),
        "seeds: seed1.safetensors holds the same weights as seed0.safetensors",
    ),
    "cloned seed tensors, saved again": (
        lambda s, d: rewrite(s, d, edit_files=_clone_resaved, fix_hashes=True),
        "seeds: seed1.safetensors holds the same tensors as seed0.safetensors",
    ),
    "duplicate seed numbers": (
        lambda s, d: rewrite(s, d, edit_json=lambda j: _seed(j, 1).update(seed=0)),
        "seeds: seed number(s) [0] appear more than once",
    ),
    # unchecked claims
    "steps below the curve": (
        lambda s, d: rewrite(s, d, edit_json=lambda j: j.update(steps=2)),
        "claims: seed 0's evaluation steps must rise within 0…2",
    ),
    "best return not the curve's": (
        lambda s, d: rewrite(s, d, edit_json=lambda j: _seed(j).update(best_return=1e6)),
        "claims: seed 0's best return and step are not its curve's best",
    ),
    "wall time inf": (
        lambda s, d: _raw_json(
            s, d, lambda t: t.replace('"wall_time": ', '"wall_time": 1e400, "x": ', 1)
        ),
        "json: number 1e400 is not a finite float",
    ),
    "NaN claim": (
        lambda s, d: _raw_json(
            s, d, lambda t: t.replace('"final_return": ', '"final_return": NaN, "y": ', 1)
        ),
        "json: non-finite number NaN",
    ),
    "Infinity claim": (
        lambda s, d: _raw_json(
            s, d, lambda t: t.replace('"best_step": ', '"best_step": Infinity, "y": ', 1)
        ),
        "json: non-finite number Infinity",
    ),
    "integer claim of 10^400": (
        lambda s, d: rewrite(s, d, edit_json=lambda j: _seed(j).update(best_step=10**400)),
        "json: integer of 401 digits; the limit is 18",
    ),
    "repeated JSON key": (
        lambda s, d: _raw_json(s, d, lambda t: t.replace('"steps": ', '"steps": 1, "steps": ', 1)),
        "json: key 'steps' appears twice in one object",
    ),
    "200k-deep JSON": (
        lambda s, d: _raw_json(
            s,
            d,
            lambda t: t.replace(
                '"method": {', '"method": {"deep": ' + "[" * 200_000 + "]" * 200_000 + ", ", 1
            ),
        ),
        "json: submission.json is nested 200002 deep; the limit is 10",
    ),
    # the file rules
    "a declared model.pkl": (
        lambda s, d: _with_members(s, d, [("model.pkl", b"\x80\x04K\x01.")]),
        "files: unexpected file 'model.pkl'",
    ),
    "a run.sh": (
        lambda s, d: _with_members(s, d, [("run.sh", b"#!/bin/sh\nrm -rf /\n")]),
        "files: unexpected file 'run.sh'",
    ),
    "an index.html": (
        lambda s, d: _with_members(s, d, [("index.html", b"<script>alert(1)</script>")]),
        "files: unexpected file 'index.html'",
    ),
    "an undeclared seed file": (
        lambda s, d: _with_members(s, d, [("seed9.safetensors", b"x" * 100)]),
        "files: unexpected ['seed9.safetensors']",
    ),
    "duplicate seed0.safetensors": (
        lambda s, d: _with_members(s, d, [("seed0.safetensors", b"x")]),
        "files: seed0.safetensors appears twice in the archive",
    ),
    "duplicate submission.json": (
        lambda s, d: _with_members(s, d, [("submission.json", b"{}")]),
        "files: submission.json appears twice in the archive",
    ),
    "unknown field in method": (
        lambda s, d: rewrite(s, d, edit_json=lambda j: j["method"].update(verified=True)),
        "schema: method: Additional properties are not allowed",
    ),
    "unknown field in hardware": (
        lambda s, d: rewrite(s, d, edit_json=lambda j: j["hardware"].update(gpu="H100")),
        "schema: hardware: Additional properties are not allowed",
    ),
    "unknown field in bipedbench": (
        lambda s, d: rewrite(s, d, edit_json=lambda j: j["bipedbench"].update(trusted=True)),
        "schema: bipedbench: Additional properties are not allowed",
    ),
    "unknown field in robustness": (
        lambda s, d: rewrite(s, d, edit_json=lambda j: _seed(j, 1)["robustness"].update(ok=1)),
        "schema: seeds/1/robustness: Additional properties are not allowed",
    ),
    "walks out of [0, 1]": (
        lambda s, d: rewrite(s, d, edit_json=lambda j: _seed(j).update(walks=7.0)),
        "schema: seeds/0/walks: 7.0 is greater than the maximum of 1",
    ),
    # denial of service
    "deflate bomb declared as 1 kB": (
        lambda s, d: _bomb(s, d, 48 * 2**20, declared=1000),
        "archive: seed0.safetensors cannot be read",
    ),
    "deflate bomb declared honestly": (
        lambda s, d: _bomb(s, d, 48 * 2**20),
        "size: seed0.safetensors is 50331648 bytes; the limit is 33554432",
    ),
    "deflate bomb declared as 0 bytes": (
        lambda s, d: _patch_central(_bomb(s, d, 40 * 2**20), d, "seed0.safetensors", _lie_size(0)),
        "archive: seed0.safetensors cannot be read",
    ),
    "padding past the total cap": (
        lambda s, d: _with_members(
            s,
            d,
            [(f"seed{k}.safetensors", bytes(25 * 2**20)) for k in (5, 6, 7)],
            compression=zipfile.ZIP_DEFLATED,
        ),
        "bytes, the total limit",
    ),
    "LZMA submission.json": (
        lambda s, d: _patch_central(
            _with_members(s, d, [], compression=zipfile.ZIP_LZMA),
            d,
            "submission.json",
            lambda *_: None,
        ),
        "archive: submission.json uses compression 14; stored or deflate",
    ),
    "unknown compression": (
        lambda s, d: _patch_central(s, d, "seed0.safetensors", _method(99)),
        "archive: seed0.safetensors uses compression 99",
    ),
    "encrypted flag": (
        lambda s, d: _patch_central(s, d, "seed0.safetensors", _flag(0x1)),
        "archive: seed0.safetensors is encrypted",
    ),
    "corrupt deflate data": (
        lambda s, d: _patch_central(
            _with_members(s, d, [], compression=zipfile.ZIP_DEFLATED),
            d,
            "seed0.safetensors",
            _corrupt_deflate,
        ),
        "archive: seed0.safetensors cannot be read",
    ),
    "a local header naming another file": (
        lambda s, d: _patch_central(s, d, "seed0.safetensors", _bad_local_name),
        "archive: seed0.safetensors cannot be read",
    ),
    "not a zip": (
        lambda s, d: d.write_bytes(b"PK\x03\x04 nothing") and d,
        "archive: not a readable",
    ),
    # oversize configs, rejected before any network is built
    "hidden sizes 14000": (
        lambda s, d: rewrite(s, d, edit_json=_agent(hidden_sizes=[14000, 14000])),
        "agent: config hidden_sizes = 14000 exceeds the verifier's cap of 4096",
    ),
    "hidden sizes 1e6": (
        lambda s, d: rewrite(s, d, edit_json=_agent(hidden_sizes=[10**6, 10**6])),
        "agent: config hidden_sizes = 1000000 exceeds",
    ),
    "hidden sizes 4096 (within the cap, not the tensors')": (
        lambda s, d: rewrite(s, d, edit_json=_agent(hidden_sizes=[4096, 4096])),
        "agent: the declared agent has",
    ),
    "ATD3_RNN window 1e9": (
        lambda s, d: rewrite(s, d, edit_json=_rnn_window(10**9)),
        "agent: config window = 1000000000 exceeds",
    ),
    "ATD3_RNN window 1000": (
        lambda s, d: rewrite(s, d, edit_json=_rnn_window(1000)),
        "agent: the declared window 1000 is outside 1…64",
    ),
    "a safetensors header of 2^60 bytes": (
        lambda s, d: rewrite(
            s,
            d,
            fix_hashes=True,
            edit_files=lambda f: f.update({"seed0.safetensors": struct.pack("<Q", 2**60) + b"{}"}),
        ),
        "tensors: seed0.safetensors is not valid safetensors (header of",
    ),
    "a tensor header naming other shapes": (
        lambda s, d: rewrite(
            s,
            d,
            fix_hashes=True,
            edit_files=lambda f: f.update(
                {
                    "seed0.safetensors": save_st(
                        {k: v[:1].clone() for k, v in load_st(f["seed0.safetensors"]).items()}
                    )
                }
            ),
        ),
        "tensors: seed0.safetensors:",
    ),
}


@pytest.mark.parametrize("case", CASES)
def test_each_hostile_archive_is_rejected_in_one_line(archive, tmp_path, case):
    make, message = CASES[case]
    bad = make(archive, tmp_path / "bad.zip")
    tracemalloc.start()
    started = time.monotonic()
    try:
        with pytest.raises(ValueError) as info:
            verify(bad, episodes=EPISODES)
        elapsed = time.monotonic() - started
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    text = str(info.value)
    assert "\n" not in text and message in text, text
    assert elapsed < 20, f"{case}: {elapsed:.1f} s"
    # what is read is capped (64 MiB in all), whatever the archive declares
    assert peak < 2 * MAX_TOTAL, f"{case}: {peak / 2**20:.0f} MiB"


def test_a_seed_label_chooses_nothing(archive, tmp_path):
    honest = verify(archive, episodes=EPISODES)
    relabelled = verify(_relabel(archive, tmp_path / "r.zip", 0, 7), episodes=EPISODES)
    assert relabelled.reevaluated[7] == honest.reevaluated[0]
    assert list(relabelled.scores) == list(honest.scores), "the same tables"


def test_the_time_budget_stops_a_slow_measurement(archive):
    with pytest.raises(ValueError, match=r"^time budget: seed 0 on bipedbench/Walker2d"):
        verify(archive, episodes=50, time_budget=0.001)


def test_a_forged_walks_claim_is_replaced_by_the_measured_walking(archive, tmp_path):
    subs = tmp_path / "subs"
    subs.mkdir()
    rewrite(archive, subs / "forged.zip", edit_json=lambda j: _seed(j).update(walks=1.0))
    text = build(subs, tmp_path / "site", episodes=EPISODES).read_text()
    row = next(line for line in text.splitlines() if line.startswith("| TD3"))
    cells = [c.strip() for c in row.strip("|").split("|")]
    assert cells[7] == "0%", row  # walking episodes: measured (the tiny policy falls)
    assert cells[11] == "*300*", row  # steps: claimed, in the claimed style


def test_a_robustness_claim_without_its_grid_is_absent(archive, tmp_path):
    subs = tmp_path / "subs"
    subs.mkdir()
    rewrite(archive, subs / "r.zip",
            edit_json=lambda j: _seed(j, 1).update(robustness={"score": 1.0}))  # fmt: skip
    text = build(subs, tmp_path / "site", episodes=EPISODES).read_text()
    assert "1.000" not in text
    row = next(line for line in text.splitlines() if line.startswith("| TD3"))
    assert [c.strip() for c in row.strip("|").split("|")][10] == "—", row


def test_the_board_survives_any_mix_of_archives(archive, tmp_path):
    subs = tmp_path / "subs"
    subs.mkdir()
    injected = "<img src=x onerror=alert(1)>\n| forged | row |"
    rewrite(archive, subs / "a-injection.zip",
            edit_json=lambda j: j["method"].update(description=injected))  # fmt: skip
    (subs / "b-honest.zip").write_bytes(archive.read_bytes())
    (subs / "c-same-again.zip").write_bytes(archive.read_bytes())
    _relabel(archive, subs / "e-relabelled.zip", 0, 5)
    bad = (
        "200k-deep JSON",
        "integer claim of 10^400",
        "not a zip",
        "deflate bomb declared as 1 kB",
        "hidden sizes 1e6",
        "duplicate submission.json",
    )
    for i, case in enumerate(bad):  # fmt: skip
        CASES[case][0](archive, subs / f"d{i}-bad.zip")
    text = build(subs, tmp_path / "site", episodes=EPISODES).read_text()
    tables, rejected = text.split("## Rejected")
    first = "which entered the board first"
    assert f"b-honest.zip: seeds: holds weights of a-injection.zip, {first}" in rejected
    assert "c-same-again.zip: identical to b-honest.zip (listed once)" in rejected
    assert "e-relabelled.zip: seeds: holds weights of a-injection.zip" in rejected
    for i, case in enumerate(bad):
        line = next(x for x in rejected.splitlines() if x.startswith(f"- d{i}-bad.zip: "))
        assert CASES[case][1].replace("|", "\\|").replace("<", "&lt;") in line, line
    label = "TD3 + r^d + r̂^g (&lt;img src=x onerror=alert(1)&gt; \\| forged \\| row \\|)"
    assert tables.count(f"| {label} |") == 2, "one row per table env (v2, v1), escaped"
    assert "<img src=x" not in text and "| forged | row |" not in text
    assert "<img src=x" not in (tmp_path / "site" / "index.html").read_text()


def test_markdown_cells_are_escaped(archive, tmp_path):
    from bipedbench.leaderboard.build import _md

    assert _md("a | b\n<b>c</b>") == "a \\| b &lt;b&gt;c&lt;/b&gt;"
    honest = json.loads(zipfile.ZipFile(archive).read("submission.json"))
    assert sha256(b"") != honest["files"]["seed0.safetensors"]
