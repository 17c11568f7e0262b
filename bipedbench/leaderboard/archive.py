"""The submission archive format, and a reader that treats every byte of it as hostile.

A submission is a zip holding exactly ``submission.json`` and one ``seed<N>.safetensors`` per
seed (the actor's raw tensors). This module owns the format — the schema, the limits, the
file rules — and reads an archive within them whatever its central directory claims:

- the archive file is at most :data:`MAX_ARCHIVE` bytes and holds at most
  :data:`MAX_MEMBERS` members, each named by the format (no other name, no duplicate, no
  directory, no symbolic link), stored or deflated (no other compression, no encryption);
- every member is *streamed*, and reading stops at :data:`MAX_MEMBER` bytes per member and
  :data:`MAX_TOTAL` in all, counted on the decompressed bytes, not the declared sizes (a
  deflate bomb that declares 1 kB stops at the cap);
- ``submission.json`` is at most :data:`MAX_JSON` bytes, nested at most :data:`MAX_DEPTH`
  deep, holds no ``NaN``/``Infinity``, no float that overflows, no integer of more than
  :data:`MAX_INT_DIGITS` digits and no repeated key, and matches ``schema.json``;
- the semantic rules the schema cannot say (:func:`check_submission`): seed numbers unique,
  every seed's weights its own file with a hash no other seed has, the declared files exactly
  the seeds' weights, the evaluation curve consistent with the claims;
- a safetensors header is parsed by :func:`tensor_header` under the same limits, so tensor
  shapes are known before anything is allocated.

Every failure is a :class:`SubmissionError` whose message is one line, ``<check>: <why>``.
Nothing here unpickles, imports or executes anything from an archive.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
import re
import stat
import struct
import zipfile
import zlib
from importlib import resources
from pathlib import Path
from typing import Any

SCHEMA_VERSION = 1

MAX_ARCHIVE = 64 * 2**20
MAX_MEMBERS = 65
MAX_MEMBER = 32 * 2**20
MAX_TOTAL = 64 * 2**20
MAX_JSON = 2**20
MAX_DEPTH = 10
MAX_INT_DIGITS = 18
MAX_TENSOR_HEADER = 2**20
MAX_TENSORS = 256

SUBMISSION_JSON = "submission.json"
_MEMBER = re.compile(r"^(submission\.json|seed[0-9]{1,6}\.safetensors)$")
_COMPRESSIONS = {zipfile.ZIP_STORED, zipfile.ZIP_DEFLATED}
_CHUNK = 2**16
_STRING = re.compile(r'"(?:[^"\\]|\\.)*"', re.DOTALL)
_NOT_BRACKET = re.compile(r"[^\[\]{}]")


class SubmissionError(ValueError):
    """A run set cannot be submitted, or an archive fails verification (one line, the check)."""


def fail(check: str, message: str) -> SubmissionError:
    """The error of a failed ``check``: one line, ``check: message``."""
    return SubmissionError(f"{check}: {' '.join(str(message).split())}")


def sha256(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def weights_name(seed: int) -> str:
    return f"seed{seed}.safetensors"


def schema() -> dict[str, Any]:
    return json.loads((resources.files("bipedbench.leaderboard") / "schema.json").read_text())


# --- reading the zip ---------------------------------------------------------------------


def read_members(path: Path) -> dict[str, bytes]:
    """Every member of the archive at ``path``, streamed under the limits of the module
    docstring; raises :class:`SubmissionError` at the first rule broken."""
    path = Path(path)
    if not path.is_file():
        raise fail("archive", f"{path} does not exist")
    size = path.stat().st_size
    if size > MAX_ARCHIVE:
        raise fail("size", f"archive is {size} bytes; the limit is {MAX_ARCHIVE}")
    try:
        zf = zipfile.ZipFile(path)
    except (zipfile.BadZipFile, zipfile.LargeZipFile, OSError, ValueError, EOFError) as exc:
        raise fail("archive", f"not a readable zip file ({exc})") from None
    with zf:
        infos = zf.infolist()
        if len(infos) > MAX_MEMBERS:
            raise fail("size", f"{len(infos)} files; the limit is {MAX_MEMBERS}")
        seen: set[str] = set()
        for info in infos:
            _check_member(info, seen)
        members, total = {}, 0
        for info in infos:
            data = _read_member(zf, info, MAX_TOTAL - total)
            total += len(data)
            members[info.filename] = data
    if SUBMISSION_JSON not in members:
        raise fail("files", "no submission.json in the archive")
    return members


def _check_member(info: zipfile.ZipInfo, seen: set[str]) -> None:
    name = info.filename
    if name.startswith(("/", "\\")) or "\\" in name or ".." in name.split("/") or ":" in name:
        raise fail("paths", f"unsafe path {name!r} (absolute, '..' or backslash)")
    if stat.S_ISLNK(info.external_attr >> 16):
        raise fail("paths", f"{name!r} is a symbolic link")
    if not _MEMBER.match(name):
        raise fail(
            "files",
            f"unexpected file {name!r}: only submission.json and seed<N>.safetensors",
        )
    if name in seen:
        raise fail("files", f"{name} appears twice in the archive")
    seen.add(name)
    if info.flag_bits & 0x1:
        raise fail("archive", f"{name} is encrypted")
    if info.compress_type not in _COMPRESSIONS:
        raise fail("archive", f"{name} uses compression {info.compress_type}; stored or deflate")
    if info.file_size > MAX_MEMBER:
        raise fail("size", f"{name} is {info.file_size} bytes; the limit is {MAX_MEMBER}")


def _read_member(zf: zipfile.ZipFile, info: zipfile.ZipInfo, room: int) -> bytes:
    """The member's bytes, decompressed a chunk at a time; stops at the per-member cap and at
    ``room`` (what the total cap leaves), whatever sizes the archive declares."""
    limit = min(MAX_JSON if info.filename == SUBMISSION_JSON else MAX_MEMBER, room)
    chunks, n = [], 0
    try:
        with zf.open(info) as f:
            while chunk := f.read(_CHUNK):
                n += len(chunk)
                if n > limit:
                    raise fail(
                        "size",
                        f"{info.filename} decompresses past {limit} bytes, the "
                        f"{'total' if limit == room else 'member'} limit (it declares "
                        f"{info.file_size})",
                    )
                chunks.append(chunk)
    except SubmissionError:
        raise
    except (zipfile.BadZipFile, zlib.error, EOFError, OSError, ValueError, RuntimeError,
            NotImplementedError) as exc:  # fmt: skip
        raise fail("archive", f"{info.filename} cannot be read ({exc})") from None
    return b"".join(chunks)


# --- JSON --------------------------------------------------------------------------------


def parse_json(data: bytes, what: str = SUBMISSION_JSON, max_depth: int = MAX_DEPTH) -> Any:
    """Strict JSON: bounded size and depth, finite numbers only, no repeated keys."""
    if len(data) > MAX_JSON:
        raise fail("size", f"{what} exceeds {MAX_JSON} bytes")
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise fail("json", f"{what} is not UTF-8 ({exc})") from None
    depth = _max_depth(text)
    if depth > max_depth:
        raise fail("json", f"{what} is nested {depth} deep; the limit is {max_depth}")
    try:
        return json.loads(
            text,
            parse_constant=_reject_constant,
            parse_float=_finite_float,
            parse_int=_bounded_int,
            object_pairs_hook=_unique_keys,
        )
    except SubmissionError:
        raise
    except (json.JSONDecodeError, RecursionError) as exc:
        raise fail("json", f"{what} is not JSON ({exc})") from None


def _max_depth(text: str) -> int:
    brackets = _NOT_BRACKET.sub("", _STRING.sub('""', text))
    depth = deepest = 0
    for c in brackets:
        depth += 1 if c in "[{" else -1
        deepest = max(deepest, depth)
    return deepest


def _reject_constant(name: str) -> Any:
    raise fail("json", f"non-finite number {name}")


def _finite_float(text: str) -> float:
    value = float(text)
    if not math.isfinite(value):
        raise fail("json", f"number {text[:40]} is not a finite float")
    return value


def _bounded_int(text: str) -> int:
    if len(text.lstrip("-")) > MAX_INT_DIGITS:
        raise fail("json", f"integer of {len(text)} digits; the limit is {MAX_INT_DIGITS}")
    return int(text)


def _unique_keys(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, value in pairs:
        if key in out:
            raise fail("json", f"key {key[:60]!r} appears twice in one object")
        out[key] = value
    return out


# --- the submission ----------------------------------------------------------------------


def read_archive(path: Path) -> tuple[dict[str, Any], dict[str, bytes]]:
    """The submission JSON and the weight files' bytes, after every check of this module."""
    members = read_members(path)
    submission = parse_json(members.pop(SUBMISSION_JSON))
    check_schema(submission)
    check_submission(submission, members)
    return submission, members


def check_schema(submission: Any) -> None:
    import jsonschema

    validator = jsonschema.Draft202012Validator(schema())
    errors = sorted(validator.iter_errors(submission), key=lambda e: list(e.absolute_path))
    if errors:
        e = errors[0]
        where = "/".join(str(p) for p in e.absolute_path) or "(top level)"
        raise fail("schema", f"{where}: {e.message[:200]}")


def check_submission(submission: dict[str, Any], blobs: dict[str, bytes]) -> None:
    """What the schema cannot say: unique seeds with their own, distinct weights; declared
    files exactly the weights, with their hashes; curves consistent with the claims."""
    seeds = submission["seeds"]
    numbers = [s["seed"] for s in seeds]
    twice = sorted({n for n in numbers if numbers.count(n) > 1})
    if twice:
        raise fail("seeds", f"seed number(s) {twice} appear more than once")
    for s in seeds:
        if s["weights"] != weights_name(s["seed"]):
            raise fail("seeds", f"seed {s['seed']}'s weights must be {weights_name(s['seed'])}")
    declared, weights = set(submission["files"]), {s["weights"] for s in seeds}
    if declared != weights:
        raise fail(
            "files",
            f"declared files {sorted(declared)} are not the seeds' weights {sorted(weights)}",
        )
    if set(blobs) != weights:
        extra, missing = sorted(set(blobs) - weights), sorted(weights - set(blobs))
        raise fail("files", f"unexpected {extra}, missing {missing}" if extra else
                   f"declared but missing: {missing}")  # fmt: skip
    hashes: dict[str, str] = {}
    for name in sorted(weights):
        digest = sha256(blobs[name])
        if digest != submission["files"][name]:
            raise fail("hashes", f"sha256 of {name} does not match submission.json")
        if digest in hashes:
            raise fail("seeds", f"{name} holds the same weights as {hashes[digest]}: one "
                       "policy cannot pose as several seeds")  # fmt: skip
        hashes[digest] = name
    steps = submission["steps"]
    for s in seeds:
        _check_curve(s, steps)


def _check_curve(seed: dict[str, Any], steps: int) -> None:
    curve = seed["evaluations"]
    where = f"seed {seed['seed']}"
    if not curve:
        raise fail("claims", f"{where} has no evaluation curve")
    at = [int(p[0]) if float(p[0]).is_integer() else -1 for p in curve]
    if any(b <= a for a, b in itertools.pairwise(at)) or at[0] < 0 or at[-1] > steps:
        raise fail("claims", f"{where}'s evaluation steps must rise within 0…{steps}")
    best = max(range(len(curve)), key=lambda i: curve[i][1])
    if seed["best_return"] != curve[best][1] or seed["best_step"] != at[best]:
        raise fail("claims", f"{where}'s best return and step are not its curve's best")
    if seed["final_return"] != curve[-1][1]:
        raise fail("claims", f"{where}'s final return is not its curve's last")


# --- safetensors -------------------------------------------------------------------------


def tensor_header(data: bytes, what: str) -> dict[str, tuple[str, tuple[int, ...]]]:
    """name → (dtype, shape) from a safetensors file's header, checked against the file:
    bounded header, finite JSON, offsets that tile the data exactly. Nothing is allocated."""
    return {name: (dtype, shape) for name, (dtype, shape, _) in _tensors(data, what).items()}


def tensor_digest(data: bytes, what: str) -> str:
    """The sha256 of a safetensors file's tensors — each name, dtype, shape and data bytes,
    in name order — read under :func:`tensor_header`'s checks. Two files holding the same
    tensors have the same digest whatever their metadata or layout."""
    header = _tensors(data, what)
    h = hashlib.sha256()
    for name in sorted(header):
        dtype, shape, (a, b) = header[name]
        h.update(json.dumps([name, dtype, list(shape), b - a]).encode())
        h.update(memoryview(data)[a:b])
    return h.hexdigest()


def _tensors(data: bytes, what: str) -> dict[str, tuple[str, tuple[int, ...], tuple[int, int]]]:
    """name → (dtype, shape, (start, end) of its bytes in ``data``) of a safetensors file,
    after every check of :func:`tensor_header`."""
    if len(data) < 8:
        raise fail("tensors", f"{what} is not valid safetensors (shorter than its header)")
    (n,) = struct.unpack("<Q", data[:8])
    if n > min(MAX_TENSOR_HEADER, len(data) - 8):
        raise fail("tensors", f"{what} is not valid safetensors (header of {n} bytes)")
    header = parse_json(data[8 : 8 + n], f"{what}'s header", max_depth=4)
    if not isinstance(header, dict):
        raise fail("tensors", f"{what} is not valid safetensors (header is not an object)")
    header.pop("__metadata__", None)
    if len(header) > MAX_TENSORS:
        raise fail("tensors", f"{what} holds {len(header)} tensors; the limit is {MAX_TENSORS}")
    sizes = {"F64": 8, "F32": 4, "F16": 2, "BF16": 2, "I64": 8, "I32": 4, "I16": 2, "I8": 1,
             "U8": 1, "BOOL": 1}  # fmt: skip
    out, spans = {}, []
    for name, t in header.items():
        ok = isinstance(t, dict) and t.get("dtype") in sizes and isinstance(t.get("shape"), list)
        shape = t.get("shape") if ok else None
        offsets = t.get("data_offsets") if ok else None
        if not (
            ok
            and all(isinstance(d, int) and 0 <= d <= 2**31 for d in shape)
            and isinstance(offsets, list)
            and len(offsets) == 2
            and all(isinstance(o, int) for o in offsets)
        ):
            raise fail("tensors", f"{what}: tensor {name[:60]!r} has a malformed header entry")
        count = math.prod(shape)
        if offsets[1] - offsets[0] != count * sizes[t["dtype"]]:
            raise fail("tensors", f"{what}: tensor {name[:60]!r}'s size does not match its shape")
        out[name] = (t["dtype"], tuple(shape), (8 + n + offsets[0], 8 + n + offsets[1]))
        spans.append(tuple(offsets))
    spans.sort()
    end = 0
    for a, b in spans:
        if a != end:
            raise fail("tensors", f"{what} is not valid safetensors (tensor data overlaps)")
        end = b
    if end != len(data) - 8 - n:
        raise fail("tensors", f"{what} is not valid safetensors (data size)")
    return out
