"""Sweeps under faults: episodes that raise SystemExit / a bare BaseException, abort their
process (os._exit) or hang, beside good ones (local executor; Ray in a slow test); workers
replaced after a timeout; the directory lock; damaged lines of results.jsonl."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from collections import Counter
from pathlib import Path

import pytest
import yaml
from conftest import FAKE_FILE, fake_episode

from bctoolkit.core.config import validate
from bctoolkit.experiments.ablation import SweepConfig, run_sweep
from bctoolkit.experiments.store import (
    ResultsStore,
    ResultsWarning,
    SweepLock,
    SweepLockedError,
    read_records,
)

REPO = Path(__file__).resolve().parents[1]

# Fake estimators that fail in a chosen way (unless ``cure_file`` exists), written to a file
# that the workers import through ``plugin_modules`` (after FAKE_FILE, whose FakePF they extend).
FAULTS = '''
import os
import signal
import time
from typing import Literal

from conftest import FakePF

from bctoolkit.core.registry import register


class Abort(BaseException):
    """Neither an Exception nor SystemExit / KeyboardInterrupt."""


@register("estimator", "fault_pf")
class FaultPF(FakePF):
    """FakePF whose first update fails as ``fault`` says, unless ``cure_file`` exists."""

    class Config(FakePF.Config):
        kind: Literal["fault_pf"] = "fault_pf"
        fault: Literal["none", "system_exit", "keyboard_interrupt", "base_exception",
                       "os_exit", "hang", "stuck"] = "none"
        cure_file: str = ""

    def update(self, obs, action=None):
        f = self.cfg.fault
        if f != "none" and not os.path.exists(self.cfg.cure_file):
            if f == "system_exit":
                raise SystemExit(3)  # what pydrake does on an .inf position
            if f == "keyboard_interrupt":
                raise KeyboardInterrupt("from the episode")
            if f == "base_exception":
                raise Abort("a bare BaseException")
            if f == "os_exit":
                os._exit(1)  # a hard abort of the worker process
            if f == "stuck":  # a hang the alarm cannot interrupt (as in native code)
                signal.pthread_sigmask(signal.SIG_BLOCK, [signal.SIGALRM])
            time.sleep(3600)  # hang
        return super().update(obs, action)
'''

# A plugin whose first import in a worker process (of the sweep started by PARENT) is slow,
# and an estimator that builds a process-wide cache slowly in the first worker that uses it:
# a timeout inside either must not break the worker's later episodes.
SLOW = '''
import os
import time
from typing import Literal

from conftest import FakePF

from bctoolkit.core.registry import register

PARENT, MARK = {parent}, {mark!r}
_CACHE = {{}}


def _first(tag):
    """True once over all processes of the sweep but its parent."""
    if os.getpid() == PARENT:
        return False
    try:
        os.close(os.open(MARK + tag, os.O_CREAT | os.O_EXCL | os.O_WRONLY))
        return True
    except FileExistsError:
        return False


if {slow_import} and _first("import"):
    time.sleep(5)  # longer than the episode timeout


@register("estimator", "slow_pf")
class SlowPF(FakePF):
    """FakePF that needs a process-wide cache, built slowly once."""

    class Config(FakePF.Config):
        kind: Literal["slow_pf"] = "slow_pf"

    def reset(self, bounds, rng):
        if _CACHE.get("started") and not _CACHE.get("done"):
            raise RuntimeError("the cache was left half-built")
        if not _CACHE.get("done"):
            _CACHE["started"] = True
            if _first("cache"):
                time.sleep(30)  # the episode timeout fires here
            _CACHE["done"] = True
        super().reset(bounds, rng)
'''


def _plugin(tmp_path: Path, text: str, stem: str) -> str:
    """Write a plugin module for the workers (this process imports the first one of a name
    only, to validate configs; a plugin's name and module stay the same)."""
    p = tmp_path / f"{stem}.py"
    p.write_text(text)
    return str(p)


def _base() -> dict:
    base = fake_episode()
    base["estimator"]["num_particles"] = 100
    base["vision"] = {"frames": 1}
    base["budget"] = {"probes": 1}
    return base


def _fault_sweep(tmp_path: Path, executor: dict) -> tuple[dict, Path]:
    cure = tmp_path / "cured"
    faults = ["system_exit", "keyboard_interrupt", "base_exception", "os_exit", "hang"]
    variants = {"OK-A": {"estimator": {"kind": "fake_pf", "num_particles": 100}},
                "OK-B": {"estimator": {"kind": "fake_pf", "num_particles": 120}}}
    for f in faults:
        variants[f.upper()] = {"estimator": {"kind": "fault_pf", "num_particles": 100,
                                             "fault": f, "cure_file": str(cure)}}
    sw = {"name": "faults", "base": _base(), "variants": variants,
          "geometries": ["fake_square"], "poses": {"count": 1, "seed": 3}, "seeds": [0],
          "executor": executor, "episode_timeout_s": 5.0,  # s, well above a good episode's
          "plugin_modules": [FAKE_FILE, _plugin(tmp_path, FAULTS, "sweep_fault_plugins")],
          "protocol": {"tuning": {"pose_seed": 12, "count": 0, "seeds": [50]}}}
    return sw, cure


def _check_faults_then_resume(tmp_path: Path, executor: dict) -> None:
    sw, cure = _fault_sweep(tmp_path, executor)
    out = tmp_path / "out"
    counts = run_sweep(validate(SweepConfig, sw), out, progress=False)
    recs = {r["method"]: r for r in read_records(out / "results.jsonl")}
    assert counts == {"total": 7, "skipped": 0, "ok": 2, "failed": 5}, recs
    recs = {r["method"]: r for r in read_records(out / "results.jsonl")}
    assert {m for m, r in recs.items() if r["status"] == "ok"} == {"OK-A", "OK-B"}
    errors = {m: r["error"] for m, r in recs.items() if r["status"] != "ok"}
    assert errors["SYSTEM_EXIT"].startswith("SystemExit")
    assert errors["KEYBOARD_INTERRUPT"].startswith("KeyboardInterrupt")
    assert errors["BASE_EXCEPTION"].startswith("Abort")
    assert "died" in errors["OS_EXIT"]  # WorkerDied (local) / WorkerCrashedError (Ray)
    assert "EpisodeTimeout" in errors["HANG"]
    # the faults are fixed: a rerun repeats only the failed episodes, which now succeed
    cure.touch()
    counts = run_sweep(validate(SweepConfig, sw), out, progress=False)
    assert counts == {"total": 7, "skipped": 2, "ok": 5, "failed": 0}
    runs = Counter(r["method"] for r in read_records(out / "results.jsonl"))
    assert runs == {"OK-A": 1, "OK-B": 1} | {m: 2 for m in errors}
    assert ResultsStore(out).finished_keys() == {r["key"] for r in recs.values()}


def test_local_sweep_survives_exit_abort_and_hang_and_resumes_failed_only(tmp_path):
    _check_faults_then_resume(tmp_path, {"kind": "local", "workers": 2})


@pytest.mark.slow
def test_ray_sweep_survives_exit_abort_and_hang_and_resumes_failed_only(tmp_path):
    pytest.importorskip("ray")
    _check_faults_then_resume(tmp_path, {"kind": "ray", "num_cpus": 2})


def test_inline_sweep_records_system_exit_and_base_exception(tmp_path):
    sw, _ = _fault_sweep(tmp_path, {"kind": "local", "start_method": "inline"})
    sw["variants"] = {k: sw["variants"][k] for k in ("OK-A", "SYSTEM_EXIT", "BASE_EXCEPTION")}
    counts = run_sweep(validate(SweepConfig, sw), tmp_path / "out", progress=False)
    assert counts == {"total": 3, "skipped": 0, "ok": 1, "failed": 2}
    errors = sorted(r["error"] for r in read_records(tmp_path / "out" / "results.jsonl")
                    if r["status"] != "ok")
    assert errors == ["Abort: a bare BaseException", "SystemExit: 3"]


def test_inline_ctrl_c_still_stops_the_sweep(tmp_path):
    sw, _ = _fault_sweep(tmp_path, {"kind": "local", "start_method": "inline"})
    sw["variants"] = {k: sw["variants"][k] for k in ("OK-A", "KEYBOARD_INTERRUPT", "OK-B")}
    with pytest.raises(KeyboardInterrupt):  # in the sweep's own process: the user's Ctrl-C
        run_sweep(validate(SweepConfig, sw), tmp_path / "out", progress=False)
    assert [r["method"] for r in read_records(tmp_path / "out" / "results.jsonl")] == ["OK-A"]
    with SweepLock(tmp_path / "out"):  # the interrupted sweep released its lock
        pass


@pytest.mark.slow
@pytest.mark.parametrize("executor", [{"kind": "local", "workers": 1},
                                      {"kind": "ray", "num_cpus": 1}])
def test_hang_the_alarm_cannot_stop_is_ended_by_the_watchdog(tmp_path, executor):
    if executor["kind"] == "ray":
        pytest.importorskip("ray")
    sw, _ = _fault_sweep(tmp_path, executor)
    sw["variants"]["STUCK"] = {"estimator": {"kind": "fault_pf", "num_particles": 100,
                                             "fault": "stuck"}}
    sw["variants"] = {k: sw["variants"][k] for k in ("OK-A", "STUCK", "OK-B")}
    sw["episode_timeout_s"] = 4.0  # the watchdog ends the worker 5 s after it
    t0 = time.time()
    counts = run_sweep(validate(SweepConfig, sw), tmp_path / "out", progress=False)
    assert counts == {"total": 3, "skipped": 0, "ok": 2, "failed": 1}
    assert time.time() - t0 < 90
    stuck = next(r for r in read_records(tmp_path / "out" / "results.jsonl")
                 if r["method"] == "STUCK")
    assert "WorkerDied" in stuck["error"]
    log = Path(stuck["episode_dir"] + ".watchdog.txt").read_text()
    assert "Timeout" in log and "in update" in log  # the hung episode's stack


def _slow_sweep(tmp_path: Path, slow_import: bool, executor: dict) -> dict:
    text = SLOW.format(parent=os.getpid(), mark=str(tmp_path / "mark-"), slow_import=slow_import)
    variants = {f"S{n}": {"estimator": {"kind": "slow_pf", "num_particles": n}}
                for n in (100, 110, 120)}
    return {"name": "slow", "base": _base(), "variants": variants,
            "geometries": ["fake_square"], "poses": {"count": 1, "seed": 3}, "seeds": [0],
            "executor": executor, "episode_timeout_s": 4.0,
            "plugin_modules": [FAKE_FILE, _plugin(tmp_path, text, "sweep_slow_plugins")],
            "protocol": {"tuning": {"pose_seed": 12, "count": 0, "seeds": [50]}}}


@pytest.mark.parametrize("executor", [
    {"kind": "local", "workers": 1},
    pytest.param({"kind": "ray", "num_cpus": 1}, marks=pytest.mark.slow)])
def test_timeout_inside_worker_state_replaces_the_worker(tmp_path, executor):
    if executor["kind"] == "ray":
        pytest.importorskip("ray")
    sw = _slow_sweep(tmp_path, False, executor)
    counts = run_sweep(validate(SweepConfig, sw), tmp_path / "out", progress=False)
    recs = read_records(tmp_path / "out" / "results.jsonl")
    errors = [r["error"] for r in recs if r["status"] != "ok"]
    # the episode that timed out while building the cache, and no other
    assert counts["ok"] == 2 and counts["failed"] == 1, errors
    assert "EpisodeTimeout" in errors[0]
    ok_pids = {r["pid"] for r in recs if r["status"] == "ok"}
    assert next(r["pid"] for r in recs if r["status"] != "ok") not in ok_pids


@pytest.mark.slow
def test_slow_worker_import_is_not_the_episode_timeout(tmp_path):
    sw = _slow_sweep(tmp_path, True, {"kind": "local", "workers": 1})
    sw["variants"] = {k: {"estimator": {"kind": "fake_pf", "num_particles": v["estimator"][
        "num_particles"]}} for k, v in sw["variants"].items()}
    counts = run_sweep(validate(SweepConfig, sw), tmp_path / "out", progress=False)
    errors = [r["error"] for r in read_records(tmp_path / "out" / "results.jsonl")
              if r["status"] != "ok"]
    assert counts["ok"] == 3, errors
    assert (tmp_path / "mark-import").exists()  # the slow import did happen in the worker


# ----------------------------------------------------------------------------- lock
HOLD = ("import sys, time\nfrom bctoolkit.experiments.store import SweepLock\n"
        "with SweepLock(sys.argv[1]):\n    print('locked', flush=True)\n    time.sleep(60)\n")


def _hold_lock(d: Path) -> subprocess.Popen:
    proc = subprocess.Popen([sys.executable, "-c", HOLD, str(d)], cwd=REPO,
                            env=dict(os.environ), stdout=subprocess.PIPE, text=True)
    assert proc.stdout.readline().strip() == "locked"
    return proc


def test_second_sweep_on_a_locked_directory_fails_naming_the_holder(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    sw, _ = _fault_sweep(tmp_path, {"kind": "local", "start_method": "inline"})
    sw["variants"] = {"OK-A": sw["variants"]["OK-A"]}
    cfg = tmp_path / "sweep.yaml"
    cfg.write_text(yaml.safe_dump(sw))
    proc = _hold_lock(out)
    try:
        with pytest.raises(SweepLockedError, match=f"pid {proc.pid} on host .* since 20"):
            run_sweep(validate(SweepConfig, sw), out, progress=False)
        r = subprocess.run([sys.executable, "-m", "bctoolkit.cli", "ablate", str(cfg), "--out",
                            str(out)], cwd=REPO, env=dict(os.environ), capture_output=True,
                           text=True, timeout=120)
        assert r.returncode != 0
        lines = r.stderr.strip().splitlines()
        assert len(lines) == 1 and f"pid {proc.pid}" in lines[0], r.stderr
        assert "Traceback" not in r.stderr
        assert not (out / "results.jsonl").exists()  # nothing ran
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=10)
    # the holder died: its stale lock file is taken over
    assert (out / ".sweep.lock").exists()
    counts = run_sweep(validate(SweepConfig, sw), out, progress=False)
    assert counts["ok"] == 1
    with SweepLock(out):  # released when the sweep ended
        pass


def test_sweep_directory_that_is_a_file_is_a_workspace_error(tmp_path):
    from bctoolkit.core.errors import WorkspaceError

    sw, _ = _fault_sweep(tmp_path, {"kind": "local", "start_method": "inline"})
    (tmp_path / "f").write_text("")
    for out in (tmp_path / "f", tmp_path / "f" / "sub"):
        with pytest.raises(WorkspaceError, match="cannot use .* as the sweep directory"):
            run_sweep(validate(SweepConfig, sw), out, progress=False)


def test_lock_is_exclusive_within_one_process_too(tmp_path):
    with SweepLock(tmp_path):
        with pytest.raises(SweepLockedError, match=f"pid {os.getpid()}"):
            SweepLock(tmp_path).acquire()
    SweepLock(tmp_path).acquire().release()


# ----------------------------------------------------------------------------- damaged lines
DAMAGED = [b"\x00\x00\x00\x00\x00\x00\n",  # a block of NULs (a crash of the file system)
           b'{"key": "\x00abc", "status": "ok"}\n',
           b'{"key": "\xff\xfeabc", "status": "ok"}\n',  # not UTF-8
           b"\xff\xfe\x00\x00garbage\n",
           b"[" * 100000 + b"\n",  # nesting deeper than the parser's recursion
           b'{"key": ["not", "a", "string"], "status": "ok"}\n',
           b'{"no key": 1}\n',
           b"not json at all\n"]


def test_damaged_results_lines_are_skipped_with_a_warning_on_resume_and_report(tmp_path):
    sw, _ = _fault_sweep(tmp_path, {"kind": "local", "start_method": "inline"})
    sw["variants"] = {k: sw["variants"][k] for k in ("OK-A", "OK-B")}
    sweep = validate(SweepConfig, sw)
    out = tmp_path / "out"
    run_sweep(sweep, out, progress=False)
    res = out / "results.jsonl"
    good = res.read_bytes().splitlines(keepends=True)
    res.write_bytes(good[0] + b"".join(DAMAGED) + good[1])
    with pytest.warns(ResultsWarning, match=f"skipped {len(DAMAGED)} unreadable line"):
        assert [r["key"] for r in read_records(res)] == [json.loads(g)["key"] for g in good]
    with pytest.warns(ResultsWarning):
        counts = run_sweep(sweep, out, progress=False)
    assert counts == {"total": 2, "skipped": 2, "ok": 0, "failed": 0}
    from bctoolkit.experiments import report

    with pytest.warns(ResultsWarning):
        assert Path(report.write_report(out)).is_file()
    r = subprocess.run([sys.executable, "-m", "bctoolkit.cli", "report", str(out)], cwd=REPO,
                       env=dict(os.environ), capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert "Traceback" not in r.stderr and "skipped 8 unreadable line" in r.stderr


def test_store_appends_cleanly_after_damaged_lines(tmp_path):
    st = ResultsStore(tmp_path)
    with st:
        st.append({"key": "a", "status": "ok"})
    with open(st.path, "ab") as f:
        f.write(b"\x00\x00\n\xff\n")
    with st:
        st.append({"key": "b", "status": "ok"})
    with pytest.warns(ResultsWarning, match="skipped 2"):
        assert st.finished_keys() == {"a", "b"}
