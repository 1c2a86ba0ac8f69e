"""Ray for real: a local Ray head started with `ray start`, a sweep joining it with
`--executor ray --address`, a worker killed mid-run and the sweep's own process killed and
resumed; every job ends with exactly one record (slow)."""

from __future__ import annotations

import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from collections import Counter
from pathlib import Path

import pytest
import yaml
from conftest import FAKE_FILE, fake_episode

from bctoolkit.experiments.store import read_records

REPO = Path(__file__).resolve().parents[1]
BIN = Path(sys.executable).parent

# A fake estimator whose updates take a while, each worker process leaving its pid in
# ``mark_dir`` (so the test can kill one mid-episode).
SLOW = '''
import os
import time
from pathlib import Path
from typing import Literal

from conftest import FakePF

from bctoolkit.core.registry import register


@register("estimator", "ray_slow_pf")
class RaySlowPF(FakePF):
    """FakePF that sleeps ``sleep_s`` per update and marks its worker's pid."""

    class Config(FakePF.Config):
        kind: Literal["ray_slow_pf"] = "ray_slow_pf"
        sleep_s: float = 0.4
        mark_dir: str = ""

    def update(self, obs, action=None):
        if self.cfg.mark_dir:
            Path(self.cfg.mark_dir, str(os.getpid())).touch()
        time.sleep(self.cfg.sleep_s)
        return super().update(obs, action)
'''


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _sweep_file(tmp_path: Path, marks: Path) -> Path:
    plugin = tmp_path / "ray_cluster_plugins.py"
    plugin.write_text(SLOW)
    base = fake_episode()
    base["vision"] = {"frames": 2}
    base["budget"] = {"probes": 1}
    est = {"kind": "ray_slow_pf", "num_particles": 100, "mark_dir": str(marks)}
    sw = {"name": "ray_cluster", "base": base,
          "variants": {"A": {"estimator": est}, "B": {"estimator": est | {"num_particles": 120}}},
          "geometries": ["fake_square"], "poses": {"count": 4, "seed": 3}, "seeds": [0, 1],
          "plugin_modules": [FAKE_FILE, str(plugin)], "episode_timeout_s": 120.0}
    path = tmp_path / "sweep.yaml"
    path.write_text(yaml.safe_dump(sw))
    return path


def _env() -> dict:
    """This tree first on the path of the head, its workers and the sweep's process."""
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(REPO), str(REPO / "tests"),
                                         env.get("PYTHONPATH", "")])
    env["RAY_USAGE_STATS_ENABLED"] = "0"
    return env


def _wait_for(pred, timeout_s: float, what: str):
    t0 = time.time()
    while time.time() - t0 < timeout_s:
        v = pred()
        if v:
            return v
        time.sleep(0.2)
    raise AssertionError(f"timed out after {timeout_s} s waiting for {what}")


def _n_records(out: Path) -> int:
    f = out / "results.jsonl"
    return len(f.read_text().splitlines()) if f.is_file() else 0


def _ablate(cfg: Path, out: Path, port: int, log) -> subprocess.Popen:
    return subprocess.Popen([str(BIN / "bctoolkit"), "ablate", str(cfg), "--out", str(out),
                             "--executor", "ray", "--address", f"127.0.0.1:{port}"],
                            env=_env(), stdout=log, stderr=subprocess.STDOUT,
                            start_new_session=True)


def _stop_cluster(pgid: int) -> None:
    """Stop this test's Ray head: every process of the session `ray start` made (its daemons
    and their workers), by its process group. Not `ray stop --force`, which would also stop
    any other Ray instance on the machine."""
    for sig in (signal.SIGTERM, signal.SIGKILL):
        try:
            os.killpg(pgid, sig)
        except ProcessLookupError:
            return
        time.sleep(2.0)


def _check_complete(out: Path) -> None:
    """Every job of the sweep has exactly one record, and it succeeded."""
    jobs = json.loads((out / "jobs.json").read_text())
    recs = read_records(out / "results.jsonl")
    keys = Counter(r["key"] for r in recs)
    assert set(keys) == {j["key"] for j in jobs} and len(jobs) == 16  # none lost
    assert max(keys.values()) == 1, keys  # none run twice (nothing had failed)
    assert all(r["status"] == "ok" for r in recs), [r.get("error") for r in recs]
    assert os.getpid() not in {r["pid"] for r in recs}


@pytest.mark.slow
def test_sweep_on_a_ray_head_survives_a_killed_worker_and_a_killed_driver(tmp_path):
    pytest.importorskip("ray")
    port = _free_port()
    ray_tmp = tempfile.mkdtemp(prefix="bct-ray-", dir="/tmp")  # short: Unix socket paths
    marks = tmp_path / "marks"
    marks.mkdir()
    cfg = _sweep_file(tmp_path, marks)
    head = None
    log = open(tmp_path / "ablate.log", "w")  # noqa: SIM115 - closed in finally
    try:
        head = subprocess.Popen([str(BIN / "ray"), "start", "--head", "--port", str(port),
                                 "--node-ip-address", "127.0.0.1", "--num-cpus", "2",
                                 "--include-dashboard=false", "--object-store-memory",
                                 "100000000", "--temp-dir", ray_tmp, "--disable-usage-stats"],
                                env=_env(), stdout=log, stderr=subprocess.STDOUT,
                                start_new_session=True)
        assert head.wait(timeout=180) == 0, (tmp_path / "ablate.log").read_text()[-3000:]
        # 1. a worker killed mid-episode: the executor reruns its job on a fresh worker and
        # the run completes without a resume
        p = _ablate(cfg, tmp_path / "one", port, log)
        pid = int(_wait_for(lambda: sorted(os.listdir(marks)), 180, "a worker's mark")[0])
        os.kill(pid, signal.SIGKILL)  # raises if that worker were gone already
        assert p.wait(timeout=300) == 0, (tmp_path / "ablate.log").read_text()[-3000:]
        _check_complete(tmp_path / "one")
        assert len(os.listdir(marks)) >= 3  # the killed worker was replaced
        # 2. the sweep's own process killed after some records: resumed by the same command
        out = tmp_path / "two"
        p = _ablate(cfg, out, port, log)
        _wait_for(lambda: _n_records(out) >= 6 or p.poll() is not None, 180, "6 records")
        os.killpg(p.pid, signal.SIGKILL)
        p.wait(timeout=30)
        n_before = _n_records(out)
        p = _ablate(cfg, out, port, log)
        assert p.wait(timeout=300) == 0, (tmp_path / "ablate.log").read_text()[-3000:]
    finally:
        log.close()
        if head is not None:
            _stop_cluster(head.pid)
        shutil.rmtree(ray_tmp, ignore_errors=True)
    _check_complete(out)
    assert 0 < n_before < 16  # the resume had work left
    with pytest.raises(ProcessLookupError):  # the head and its workers are gone
        os.killpg(head.pid, 0)
