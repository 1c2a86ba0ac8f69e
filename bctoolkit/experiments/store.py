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

import fcntl
import gzip
import hashlib
import json
import lzma
import math
import os
import socket
import time
import warnings
from collections.abc import Iterable, Iterator
from enum import Enum
from pathlib import Path
from typing import Any

import numpy as np

from bctoolkit.core.errors import WorkspaceError

__all__ = ["config_key", "canonical_json", "to_jsonable", "ResultsStore", "read_records",
           "latest_by_key", "ResultsWarning", "SweepLock", "SweepLockedError", "write_archive",
           "results_path"]

RESULTS_FILE = "results.jsonl"
ARCHIVE_FILE = "results.jsonl.xz"  # a finished sweep's records, compressed (what results/ keeps)
LOCK_FILE = ".sweep.lock"
UNAVAILABLE = "NotAvailableError"  # a method that refuses here (missing GPU, package, weights)


class ResultsWarning(UserWarning):
    """Lines of a results file were skipped (damaged: not a record)."""


class SweepLockedError(WorkspaceError):
    """Another live sweep process holds the directory's lock."""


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
    """All complete records of a results file, in file order. A torn last line is skipped;
    so, with a :class:`ResultsWarning`, is any other line that is not a record (NUL or
    non-UTF-8 bytes, not JSON, no string ``key``)."""
    p = Path(path)
    if not p.is_file():
        return []
    opener = {".xz": lzma.open, ".gz": gzip.open}.get(p.suffix, open)
    try:
        out, bad = _read_lines(opener, p)
    except (lzma.LZMAError, gzip.BadGzipFile, EOFError) as e:
        raise WorkspaceError(f"{p}: not a readable {p.suffix} archive ({e}); write it again "
                             f"from results.jsonl with `bctoolkit report DIR --archive`") from e
    if bad:
        shown = ", ".join(map(str, bad[:10])) + (", ..." if len(bad) > 10 else "")
        warnings.warn(f"{p}: skipped {len(bad)} unreadable line(s) (line {shown}): not a "
                      f"UTF-8 JSON record with a 'key'", ResultsWarning, stacklevel=2)
    return out


def _read_lines(opener, p: Path) -> tuple[list[dict], list[int]]:
    """The records of a results file and the numbers of its unreadable lines."""
    out, bad = [], []
    with opener(p, "rb") as f:
        for n, raw in enumerate(f, 1):
            if not raw.endswith(b"\n"):
                break  # torn tail from a kill during the write
            line = raw.strip()
            if not line:
                continue
            rec = _parse_line(line)
            if rec is None:
                bad.append(n)
            else:
                out.append(rec)
    return out, bad


def _parse_line(line: bytes) -> dict | None:
    """The record one line holds, or None when it holds none."""
    if b"\0" in line:
        return None
    try:
        rec = json.loads(line.decode("utf-8"))
    except (ValueError, RecursionError):  # UnicodeDecodeError, JSONDecodeError, deep nesting
        return None
    if isinstance(rec, dict) and isinstance(rec.get("key"), str):
        return rec
    return None


def results_path(directory: str | Path) -> Path:
    """A sweep directory's results file: ``results.jsonl``, else its archive
    ``results.jsonl.xz`` (:func:`write_archive`), else the ``results.jsonl`` that is missing."""
    d = Path(directory)
    return next((d / f for f in (RESULTS_FILE, ARCHIVE_FILE) if (d / f).is_file()),
                d / RESULTS_FILE)


def write_archive(records: Iterable[dict], path: str | Path) -> Path:
    """``records`` (one per key, as :func:`latest_by_key` keeps them; an error record's
    traceback cut, its message kept) as an xz-compressed results file at ``path``."""
    p = Path(path)
    tmp = p.with_name(p.name + ".tmp")
    with lzma.open(tmp, "wt", encoding="utf-8", preset=9) as f:
        for rec in latest_by_key(records).values():
            rec = {k: v for k, v in rec.items() if k != "traceback"}
            f.write(canonical_json(rec) + "\n")
    os.replace(tmp, p)
    return p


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

    def finished_keys(self, include_failed: bool = False,
                      include_unavailable: bool = False) -> set[str]:
        """Keys with a successful record (and failed ones too when ``include_failed``; only the
        refusals of a method that is not available here when ``include_unavailable``)."""
        return {k for k, r in self.latest().items()
                if r.get("status") == "ok" or include_failed
                or (include_unavailable and str(r.get("error", "")).startswith(UNAVAILABLE))}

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


class SweepLock:
    """Exclusive lock on a sweep directory: an ``fcntl`` lock on ``.sweep.lock``, which holds
    the owner's pid, host and start time. The kernel drops it when its process dies, so a
    killed sweep's stale lock file is simply taken over."""

    def __init__(self, directory: str | Path):
        self.path = Path(directory) / LOCK_FILE
        self._fd: int | None = None

    def acquire(self) -> SweepLock:
        """Take the lock or raise :class:`SweepLockedError` naming its holder."""
        try:
            fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
        except OSError as e:
            raise WorkspaceError(f"cannot create the sweep lock {self.path}: "
                                 f"{e.strerror}") from None
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            holder = _lock_holder(fd)
            os.close(fd)
            raise SweepLockedError(
                f"{self.path.parent} is in use by another sweep ({holder}); wait for it to "
                f"end, stop it, or choose another --out") from None
        info = {"pid": os.getpid(), "host": socket.gethostname(), "since": time.time()}
        os.ftruncate(fd, 0)
        os.pwrite(fd, (json.dumps(info) + "\n").encode(), 0)
        self._fd = fd
        return self

    def release(self) -> None:
        """Drop the lock (the file stays: deleting it would race with a waiting process)."""
        if self._fd is not None:
            os.ftruncate(self._fd, 0)
            os.close(self._fd)  # closing the descriptor releases the flock
            self._fd = None

    def __enter__(self) -> SweepLock:
        return self.acquire()

    def __exit__(self, *exc) -> None:
        self.release()


def _lock_holder(fd: int) -> str:
    """'pid P on host H since T' from a lock file's contents, as far as they can be read."""
    try:
        info = json.loads(os.pread(fd, 4096, 0).decode("utf-8"))
        since = time.strftime("%Y-%m-%d %H:%M:%S", time.localtime(float(info["since"])))
        return f"pid {int(info['pid'])} on host {info['host']} since {since}"
    except (ValueError, KeyError, TypeError, OSError):
        return "its pid and host are not written yet"
