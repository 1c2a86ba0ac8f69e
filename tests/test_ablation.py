"""Sweeps on fake plugins: expansion, the durable store, local executor (process pool),
failures, resume after interruption (in-process and kill -9), Ray (slow)."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from collections import Counter
from pathlib import Path

import numpy as np
import pytest
import yaml
from conftest import FAKE_FILE, fake_episode

from bctoolkit.core.config import EpisodeConfig, validate
from bctoolkit.experiments.ablation import SweepConfig, expand, run_sweep
from bctoolkit.experiments.store import ResultsStore, config_key, read_records

REPO = Path(__file__).resolve().parents[1]


def sweep_dict(**over) -> dict:
    base = fake_episode()
    base["estimator"]["num_particles"] = 150
    base["vision"] = {"frames": 1}
    base["budget"] = {"probes": 1}
    d = {
        "name": "tiny",
        "base": base,
        "variants": {
            "FAKE-C": {"estimator": {"kind": "fake_pf", "num_particles": 150},
                       "policy": {"kind": "fake_first"}},
            "FAKE-V": {"estimator": {"kind": "fake_pf", "num_particles": 150}, "vision_only": True},
        },
        "geometries": ["fake_square", {"kind": "fake_square", "block_height": 0.04}],
        "poses": {"count": 2, "seed": 11},
        "seeds": [0, 1],
        "executor": {"kind": "local", "workers": 2},
        "plugin_modules": [FAKE_FILE],
        "protocol": {"tuning": {"pose_seed": 12, "count": 2, "seeds": [50]}},
    }
    d.update(over)
    return d


def _sweep(**over) -> SweepConfig:
    return validate(SweepConfig, sweep_dict(**over))


def test_expand_product_keys_and_vision_only(tmp_path):
    jobs = expand(_sweep(), ".", tmp_path)
    assert len(jobs) == 2 * 2 * 2 * 2
    assert len({j["key"] for j in jobs}) == len(jobs)
    for j in jobs:
        assert j["key"] == config_key(j["config"])
        # the job's config is exactly what validating it again gives (no shortcut drift)
        assert validate(EpisodeConfig, j["config"]).model_dump(mode="json") == j["config"]
        assert j["config"]["name"] == j["method"]
        probes = j["config"]["budget"]["probes"]
        assert probes == (0 if j["method"] == "FAKE-V" else 1)
    # same poses for every geometry and method, from the pose seed
    poses = {tuple(j["config"]["scenario"]["hole_pose"]) for j in jobs}
    assert len(poses) == 2
    assert jobs == expand(_sweep(), ".", tmp_path)  # deterministic
    other = expand(_sweep(poses={"count": 2, "seed": 12}), ".", tmp_path)
    assert {tuple(j["config"]["scenario"]["hole_pose"]) for j in other}.isdisjoint(poses)
    # poses are inside the prior's support
    for p in poses:
        assert abs(p[0] - 0.55) <= 0.012 and abs(p[1]) <= 0.012


def test_store_repairs_torn_tail(tmp_path):
    st = ResultsStore(tmp_path)
    with st:
        st.append({"key": "a", "status": "ok"})
        st.append({"key": "b", "status": "error"})
    with open(st.path, "ab") as f:
        f.write(b'{"key": "c", "stat')  # a kill -9 in the middle of a write
    assert [r["key"] for r in read_records(st.path)] == ["a", "b"]
    with st:
        st.append({"key": "d", "status": "ok"})
    assert [r["key"] for r in read_records(st.path)] == ["a", "b", "d"]
    assert st.finished_keys() == {"a", "d"}
    assert st.finished_keys(include_failed=True) == {"a", "b", "d"}
    assert st.path.read_bytes().endswith(b"\n")
    with st:  # a method that refuses here: not retried unless asked
        st.append({"key": "e", "status": "error", "error": "NotAvailableError: needs CUDA"})
    assert st.finished_keys(include_unavailable=True) == {"a", "d", "e"}
    assert st.finished_keys() == {"a", "d"}


def test_local_sweep_with_failures_then_resume_repeats_nothing(tmp_path):
    sw = sweep_dict(geometries=["fake_square"])
    sw["variants"]["FAKE-BAD"] = {"estimator": {"kind": "fake_pf", "num_particles": 150},
                                  "policy": {"kind": "fake_first"},
                                  "scenario": {"world": {"kind": "fake_world",
                                                         "fail_on": "insert"}}}
    sweep = validate(SweepConfig, sw)
    counts = run_sweep(sweep, tmp_path, progress=False)
    assert counts == {"total": 12, "skipped": 0, "ok": 8, "failed": 4}
    recs = read_records(tmp_path / "results.jsonl")
    assert len(recs) == 12
    bad = [r for r in recs if r["method"] == "FAKE-BAD"]
    assert all(r["status"] == "error" and "fake world failure in insert" in r["error"] for r in bad)
    assert all("Traceback" in r["traceback"] for r in bad)
    ok = [r for r in recs if r["status"] == "ok"]
    assert {r["pid"] for r in ok} != {os.getpid()}  # ran in worker processes
    for r in ok:
        assert Path(r["episode_dir"], "summary.json").is_file()
        assert r["summary"]["num_probes"] == (0 if r["method"] == "FAKE-V" else 1)
    # rerun without retrying failures: nothing runs
    sweep2 = validate(SweepConfig, {**sw, "retry_failed": False})
    assert run_sweep(sweep2, tmp_path, progress=False)["skipped"] == 12
    assert len(read_records(tmp_path / "results.jsonl")) == 12
    # default: only the failures are retried
    counts = run_sweep(sweep, tmp_path, progress=False, executor=_inline())
    assert counts == {"total": 12, "skipped": 8, "ok": 0, "failed": 4}


def _inline():
    from bctoolkit.experiments.executors import LocalExecutor

    return LocalExecutor(LocalExecutor.Config(start_method="inline"))


class _Stop(Exception):
    pass


def test_interrupted_sweep_resumes_without_loss_or_repeat(tmp_path):
    sweep = _sweep()
    seen = []

    def interrupt(rec):
        seen.append(rec["key"])
        if len(seen) == 5:
            raise _Stop

    with pytest.raises(_Stop):
        run_sweep(sweep, tmp_path, progress=False, executor=_inline(), on_record=interrupt)
    assert len(read_records(tmp_path / "results.jsonl")) == 5
    counts = run_sweep(sweep, tmp_path, progress=False, executor=_inline())
    assert counts["skipped"] == 5 and counts["ok"] == 11
    keys = Counter(r["key"] for r in read_records(tmp_path / "results.jsonl"))
    assert sorted(keys) == sorted(j["key"] for j in expand(sweep, ".", None))
    assert set(keys.values()) == {1}


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    try:  # a zombie is dead for our purpose
        with open(f"/proc/{pid}/stat") as f:
            return f.read().split(")")[-1].split()[0] != "Z"
    except OSError:
        return False


def test_kill_9_loses_only_in_flight_and_workers_exit(tmp_path):
    sw = sweep_dict(name="kill9", seeds=[0, 1])
    sw["base"]["scenario"]["world"] = {"kind": "fake_world", "sleep_s": 0.05}
    cfg = tmp_path / "sweep.yaml"
    cfg.write_text(yaml.safe_dump(sw))
    out = tmp_path / "out"
    res = out / "results.jsonl"
    cmd = [sys.executable, "-c", "from bctoolkit.cli import app; app()", "ablate", str(cfg),
           "--out", str(out)]
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    proc = subprocess.Popen(cmd, cwd=REPO, env=env, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    try:
        t0 = time.time()
        while time.time() - t0 < 120:
            if res.is_file() and len(read_records(res)) >= 3:
                break
            time.sleep(0.05)
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(timeout=10)
    finally:
        if proc.poll() is None:
            os.kill(proc.pid, signal.SIGKILL)
    before = read_records(res)
    assert 3 <= len(before) < 16
    workers = {r["pid"] for r in before}
    t0 = time.time()
    while any(_alive(p) for p in workers) and time.time() - t0 < 10:
        time.sleep(0.2)
    assert not any(_alive(p) for p in workers), "pool workers outlived the killed sweep"
    # resume (in-process): everything finished before the kill is kept, nothing is repeated
    sweep = validate(SweepConfig, sw)
    counts = run_sweep(sweep, out, progress=False, executor=_inline())
    assert counts["skipped"] == len(before) and counts["ok"] == 16 - len(before)
    after = read_records(res)
    keys = Counter(x["key"] for x in after)
    assert len(keys) == 16 and set(keys.values()) == {1}
    assert [x["key"] for x in after[: len(before)]] == [x["key"] for x in before]


def test_dying_worker_is_recorded_and_others_finish(tmp_path):
    sw = sweep_dict()
    sw["variants"] = {"OK": {"estimator": {"kind": "fake_pf", "num_particles": 100}},
                      "CRASH": {"estimator": {"kind": "fake_pf", "num_particles": 100,
                                              "crash": True}}}
    sw["geometries"] = ["fake_square"]
    sw["poses"] = {"count": 1, "seed": 3}
    sw["seeds"] = [0, 1]
    sweep = validate(SweepConfig, sw)
    counts = run_sweep(sweep, tmp_path, progress=False)
    assert counts["ok"] == 2 and counts["failed"] == 2
    recs = read_records(tmp_path / "results.jsonl")
    crash = [r for r in recs if r["method"] == "CRASH"]
    assert all(r["status"] == "error" and "WorkerDied" in r["error"] for r in crash)


@pytest.mark.slow
def test_ray_sweep_local_instance(tmp_path):
    pytest.importorskip("ray")
    sweep = _sweep(executor={"kind": "ray", "num_cpus": 2})
    counts = run_sweep(sweep, tmp_path, progress=False)
    assert counts == {"total": 16, "skipped": 0, "ok": 16, "failed": 0}
    recs = read_records(tmp_path / "results.jsonl")
    assert all(r["status"] == "ok" for r in recs)
    assert {r["pid"] for r in recs} != {os.getpid()}
    # same episodes as the local executor would give (deterministic per config)
    local = tmp_path / "local"
    run_sweep(_sweep(), local, progress=False, executor=_inline())
    a = {r["key"]: r["summary"]["estimate"] for r in recs}
    b = {r["key"]: r["summary"]["estimate"] for r in read_records(local / "results.jsonl")}
    assert a == b
    assert np.isfinite([r["summary"]["add_s_m"] for r in recs]).all()


def test_cli_ablate_local_writes_report(tmp_path):
    from typer.testing import CliRunner

    from bctoolkit.cli import app

    sw = sweep_dict(geometries=["fake_square"], seeds=[0])
    cfg = tmp_path / "s.yaml"
    cfg.write_text(yaml.safe_dump(sw))
    out = tmp_path / "o"
    r = CliRunner().invoke(app, ["ablate", str(cfg), "--out", str(out), "--executor", "local",
                                 "--workers", "1", "--set", "poses.count=1"])
    assert r.exit_code == 0, r.output
    assert len(read_records(out / "results.jsonl")) == 2
    assert f"report: {out / 'report.md'}" in r.output
    head = json.loads((out / "headline.json").read_text())
    assert head["ours"] == "BC-IG"


@pytest.mark.parametrize("name", ["demo", "table1_small", "table1"])
def test_shipped_sweeps_expand(name):
    """Job count and vision-only budgets; the hold-out itself: test_holdout.py."""
    from bctoolkit.experiments.ablation import load_sweep

    sweep, base_dir = load_sweep(REPO / "configs" / f"{name}.yaml")
    jobs = expand(sweep, base_dir, None)
    n_geo = len(sweep.geometries)
    assert len(jobs) == len(sweep.variants) * n_geo * sweep.poses.count * len(sweep.seeds)
    assert {"BC-IG", "BCv-SMC", "Man-UKF"} <= set(sweep.variants)
    for j in jobs:  # vision-only variants run no probes
        assert (j["config"]["budget"]["probes"] == 0) == j["vision_only"]


def test_episode_yaml_is_bc_ig_on_rectangle_teeth():
    from bctoolkit.core.config import load_config

    cfg = load_config(EpisodeConfig, REPO / "configs" / "episode.yaml",
                      ["budget.probes=2", "estimator.num_particles=300", "seed=4",
                       "scenario.hole_pose=[0.55, 0.001, 0.2]", "vision.frames=1"])
    kinds = (cfg.estimator.kind, cfg.policy.kind, cfg.scenario.geometry.kind)
    assert kinds == ("smc", "info_gain", "rectangle_teeth")
    budgets = (cfg.budget.probes, cfg.estimator.num_particles, cfg.seed, cfg.vision.frames)
    assert budgets == (2, 300, 4, 1)
    assert cfg.scenario.hole_pose == [0.55, 0.001, 0.2]


def test_ctrl_c_stops_promptly_keeps_finished_and_stops_workers(tmp_path):
    sw = sweep_dict(name="sigint")
    sw["base"]["scenario"]["world"] = {"kind": "fake_world", "sleep_s": 0.3}
    cfg = tmp_path / "sweep.yaml"
    cfg.write_text(yaml.safe_dump(sw))
    out = tmp_path / "out"
    res = out / "results.jsonl"
    cmd = [sys.executable, "-c", "from bctoolkit.cli import app; app()", "ablate", str(cfg),
           "--out", str(out)]
    proc = subprocess.Popen(cmd, cwd=REPO, env={**os.environ, "OMP_NUM_THREADS": "1"},
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    try:
        t0 = time.time()
        while time.time() - t0 < 120 and not (res.is_file() and read_records(res)):
            time.sleep(0.05)
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130
    assert "run the same command again to resume" in err
    recs = read_records(res)
    assert 1 <= len(recs) < 16 and all(r["status"] == "ok" for r in recs)
    workers = {r["pid"] for r in recs}
    t0 = time.time()
    while any(_alive(p) for p in workers) and time.time() - t0 < 10:
        time.sleep(0.1)
    assert not any(_alive(p) for p in workers)


def test_sweep_runs_scenario_major(tmp_path):
    seen = []
    run_sweep(_sweep(), tmp_path, progress=False, executor=_inline(),
              on_record=lambda r: seen.append(r))
    jobs = {j["key"]: j for j in expand(_sweep(), ".", None)}
    order = [(r["seed"], r["pose_index"], jobs[r["key"]]["geometry_index"], r["method"])
             for r in seen]
    methods = ["FAKE-C", "FAKE-V"]
    assert order == sorted(order, key=lambda t: (t[0], t[1], t[2], methods.index(t[3])))
    assert [r["method"] for r in seen[:2]] == ["FAKE-C", "FAKE-V"]


def test_hung_episode_is_failed_by_the_timeout(tmp_path):
    # the timeout leaves the FAST episode a wide margin on a loaded machine (it takes ~0.1-0.5 s)
    sw = sweep_dict(geometries=["fake_square"], seeds=[0], episode_timeout_s=2.0)
    sw["poses"] = {"count": 1, "seed": 3}
    sw["variants"] = {"SLOW": {"scenario": {"world": {"kind": "fake_world", "sleep_s": 8.0}}},
                      "FAST": {"estimator": {"kind": "fake_pf", "num_particles": 100}}}
    t0 = time.time()
    counts = run_sweep(validate(SweepConfig, sw), tmp_path, progress=False, executor=_inline())
    assert time.time() - t0 < 7.5  # the SLOW episode was cut at 2 s, not run for its 8 s
    assert counts["ok"] == 1 and counts["failed"] == 1
    slow = next(r for r in read_records(tmp_path / "results.jsonl") if r["method"] == "SLOW")
    assert "EpisodeTimeout" in slow["error"] and "episode_timeout_s" in slow["error"]


def test_a_method_unavailable_here_is_not_retried_unless_asked(tmp_path):
    sw = sweep_dict(geometries=["fake_square"], seeds=[0])
    sw["variants"] = {"FAKE-V": sw["variants"]["FAKE-V"],
                      "FP": {"estimator": {"kind": "foundationpose"}, "vision_only": True}}
    counts = run_sweep(validate(SweepConfig, sw), tmp_path, progress=False, executor=_inline())
    assert counts == {"total": 4, "skipped": 0, "ok": 2, "failed": 2}
    fp = [r for r in read_records(tmp_path / "results.jsonl") if r["method"] == "FP"]
    assert all(r["error"].startswith("NotAvailableError") for r in fp)
    # default: the refusals stand, nothing runs again
    counts = run_sweep(validate(SweepConfig, sw), tmp_path, progress=False, executor=_inline())
    assert counts["skipped"] == 4 and counts["failed"] == 0
    again = validate(SweepConfig, {**sw, "retry_unavailable": True})
    counts = run_sweep(again, tmp_path, progress=False, executor=_inline())
    assert counts == {"total": 4, "skipped": 2, "ok": 0, "failed": 2}
