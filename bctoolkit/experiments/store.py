"""Durable, resumable results store: one JSON object per line in ``results.jsonl``.

Each finished episode (or failure) is one line, keyed by :func:`config_key`, a hash of its
resolved episode config. Appends are flushed and ``fsync``-ed before the next episode is
accepted, so a sweep killed at any moment (even ``kill -9``) loses at most the episodes in
flight. A line cut short by a kill is not valid JSON: :meth:`ResultsStore.open` drops it
and truncates the file back to the last complete line before appending again.

Only the sweep's parent process writes the file (workers return their records), so lines
never interleave.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
from collections.abc import Iterable, Iterator
from enum import Enum
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["config_key", "canonical_json", "to_jsonable", "ResultsStore", "read_records",
           "latest_by_key"]

RESULTS_FILE = "results.jsonl"


def to_jsonable(obj: Any) -> Any:
    """numpy arrays/scalars, Paths, tuples, enums -> plain JSON types; non-finite floats -> None."""
    if isinstance(obj, dict):
        return {str(k): to_jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [to_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return to_jsonable(obj.tolist())
    if isinstance(obj, (bool, np.bool_)):
        return bool(obj)
    if isinstance(obj, (np.integer,)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        f = float(obj)
        return f if math.isfinite(f) else None
    if isinstance(obj, Path):
        return str(obj)
    if isinstance(obj, Enum):
        return to_jsonable(obj.value)
    return obj


def canonical_json(obj: Any) -> str:
    """Sorted-key compact JSON; plain-JSON input takes the fast path (same output)."""
    try:
        return json.dumps(obj, sort_keys=True, separators=(",", ":"), allow_nan=False)
    except (TypeError, ValueError):
        return json.dumps(to_jsonable(obj), sort_keys=True, separators=(",", ":"))


def config_key(resolved: dict) -> str:
    """16-hex-digit SHA-256 of the canonical JSON of a resolved episode config (a dict from
    ``EpisodeConfig.model_dump(mode="json")``). Equal configs give equal keys."""
    return hashlib.sha256(canonical_json(resolved).encode()).hexdigest()[:16]


def read_records(path: str | Path) -> list[dict]:
    """All complete records of a results file, in file order; a torn last line is skipped."""
    p = Path(path)
    if not p.is_file():
        return []
    out = []
    with p.open("rb") as f:
        for raw in f:
            if not raw.endswith(b"\n"):
                break  # torn tail from a kill during the write
            line = raw.strip()
            if not line:
                continue
            try:
                rec = json.loads(line)
            except json.JSONDecodeError:
                continue
            if isinstance(rec, dict) and "key" in rec:
                out.append(rec)
    return out


def latest_by_key(records: Iterable[dict]) -> dict[str, dict]:
    """One record per key: the last successful one if any, else the last failure."""
    best: dict[str, dict] = {}
    for rec in records:
        k = rec["key"]
        prev = best.get(k)
        if prev is None or rec.get("status") == "ok" or prev.get("status") != "ok":
            best[k] = rec
    return best


class ResultsStore:
    """Append-only JSONL store of episode records under a sweep directory."""

    def __init__(self, directory: str | Path, filename: str = RESULTS_FILE):
        self.directory = Path(directory)
        self.path = self.directory / filename
        self._f = None

    # ------------------------------------------------------------------ reading
    def records(self) -> list[dict]:
        return read_records(self.path)

    def latest(self) -> dict[str, dict]:
        return latest_by_key(self.records())

    def finished_keys(self, include_failed: bool = False) -> set[str]:
        """Keys with a successful record (and failed ones too when ``include_failed``)."""
        return {k for k, r in self.latest().items() if include_failed or r.get("status") == "ok"}

    # ------------------------------------------------------------------ writing
    def open(self) -> ResultsStore:
        self.directory.mkdir(parents=True, exist_ok=True)
        new = not self.path.exists()
        self._repair_tail()
        self._f = open(self.path, "ab")
        if new:  # make the new file's directory entry durable too
            fd = os.open(self.directory, os.O_RDONLY)
            try:
                os.fsync(fd)
            finally:
                os.close(fd)
        return self

    def _repair_tail(self) -> None:
        """Truncate a torn last line (no trailing newline) so the next append starts clean."""
        if not self.path.is_file():
            return
        size = self.path.stat().st_size
        if size == 0:
            return
        with open(self.path, "rb+") as f:
            f.seek(size - 1)
            if f.read(1) == b"\n":
                return
            # scan back to the last newline
            pos, chunk = size, 65536
            keep = 0
            while pos > 0:
                start = max(0, pos - chunk)
                f.seek(start)
                buf = f.read(pos - start)
                i = buf.rfind(b"\n")
                if i >= 0:
                    keep = start + i + 1
                    break
                pos = start
            f.truncate(keep)
            f.flush()
            os.fsync(f.fileno())

    def append(self, record: dict) -> None:
        """Write one record as a line, flush and fsync before returning."""
        if "key" not in record:
            raise ValueError("a results record needs a 'key'")
        if self._f is None:
            self.open()
        line = (canonical_json(record) + "\n").encode()
        self._f.write(line)
        self._f.flush()
        os.fsync(self._f.fileno())

    def close(self) -> None:
        if self._f is not None:
            self._f.close()
            self._f = None

    def __enter__(self) -> ResultsStore:
        return self.open()

    def __exit__(self, *exc) -> None:
        self.close()

    def __iter__(self) -> Iterator[dict]:
        return iter(self.records())
