"""Bad input on the command line: each case is one typed line on stderr, no traceback, a
non-zero exit code; nothing already written is overwritten; code runs only from where the
README's "Security" section says. The CLI runs in a subprocess on the fake plugins of
tests/conftest.py (no Drake world is built)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
import yaml
from conftest import FAKE_FILE, fake_episode

REPO = Path(__file__).resolve().parents[1]
TESTS = Path(__file__).resolve().parent
# `bctoolkit` with the fake plugins registered (the `run` command has no plugin_modules)
WITH_FAKES = (f"import sys; sys.path.insert(0, {str(TESTS)!r}); import conftest; "
              f"from bctoolkit.cli import main; sys.argv[0] = 'bctoolkit'; main()")


def cli(*args, cwd=None, fakes=False) -> subprocess.CompletedProcess:
    """Run ``bctoolkit ARGS`` in a subprocess on this checkout."""
    env = dict(os.environ, PYTHONPATH=str(REPO), MPLBACKEND="Agg")
    head = ["-c", WITH_FAKES] if fakes else ["-m", "bctoolkit.cli"]
    return subprocess.run([sys.executable, *head, *map(str, args)], cwd=cwd or REPO, env=env,
                          capture_output=True, text=True, timeout=120)


def assert_one_line_error(r: subprocess.CompletedProcess, *words: str) -> str:
    """Exit code 1, exactly one ``error: ...`` line on stderr naming ``words``, no traceback."""
    assert "Traceback" not in r.stderr + r.stdout, r.stderr[-3000:]
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), r.stderr[-3000:]
    assert r.returncode == 1, (r.returncode, r.stderr)
    for w in words:
        assert w in lines[0], (w, lines[0])
    return lines[0]


def _episode_yaml(tmp_path: Path) -> Path:
    ep = fake_episode()
    ep["estimator"]["num_particles"] = 50
    ep["vision"], ep["budget"] = {"frames": 1}, {"probes": 1}
    p = tmp_path / "ep.yaml"
    p.write_text(yaml.safe_dump(ep))
    return p


def _sweep_yaml(tmp_path: Path, seeds=(0,)) -> Path:
    base = fake_episode()
    base["estimator"]["num_particles"] = 50
    base["vision"], base["budget"] = {"frames": 1}, {"probes": 1}
    sw = {"name": "bad", "base": base,
          "variants": {"A": {"estimator": {"kind": "fake_pf", "num_particles": 50}}},
          "poses": {"count": 1, "seed": 1}, "seeds": list(seeds),
          "executor": {"kind": "local", "workers": 1}, "plugin_modules": [FAKE_FILE]}
    p = tmp_path / "sweep.yaml"
    p.write_text(yaml.safe_dump(sw))
    return p


def _unwritable(tmp_path: Path) -> Path:
    """A directory path that cannot be created: under a read-only directory, or (as root,
    whom permissions do not stop) under /sys or /proc, where mkdir fails for everyone."""
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o500)
    candidates = (ro / "out", Path("/sys/bctoolkit-unwritable-test"),
                  Path("/proc/bctoolkit-unwritable-test"))
    for target in candidates:
        try:
            target.mkdir()
        except OSError:
            return target
        target.rmdir()
    raise AssertionError(f"expected one of {candidates} to be uncreatable")


# ----------------------------------------------------------------------------- run --out
def test_run_out_over_an_episode_directory_is_refused_unless_force(tmp_path):
    ep, out = _episode_yaml(tmp_path), tmp_path / "ep1"
    out.mkdir()
    (out / "summary.json").write_text('{"earlier": true}')
    (out / "resolved_config.yaml").write_text("earlier: true\n")
    r = cli("run", ep, "--out", out, fakes=True)
    assert_one_line_error(r, str(out), "summary.json", "--force")
    assert json.loads((out / "summary.json").read_text()) == {"earlier": True}
    assert (out / "resolved_config.yaml").read_text() == "earlier: true\n"
    r = cli("run", ep, "--out", out, "--force", fakes=True)
    assert r.returncode == 0, r.stderr[-3000:]
    assert "add_s_m" in json.loads((out / "summary.json").read_text())


def test_run_out_into_an_unrelated_or_empty_directory_is_fine(tmp_path):
    out = tmp_path / "mine"
    out.mkdir()
    (out / "notes.txt").write_text("keep")
    r = cli("run", _episode_yaml(tmp_path), "--out", out, fakes=True)
    assert r.returncode == 0, r.stderr[-3000:]
    assert (out / "notes.txt").read_text() == "keep" and (out / "summary.json").is_file()


def test_run_help_says_an_episode_directory_needs_force():
    r = cli("run", "--help")
    assert r.returncode == 0 and "--force" in r.stdout and "refused" in r.stdout


@pytest.mark.parametrize("where", ["file", "under_file", "unwritable"])
def test_run_out_at_a_file_or_unwritable_place_is_a_typed_error(tmp_path, where):
    f = tmp_path / "afile"
    f.write_text("x")
    out = {"file": f, "under_file": f / "sub", "unwritable": None}[where]
    out = _unwritable(tmp_path) if out is None else out
    r = cli("run", _episode_yaml(tmp_path), "--out", out, fakes=True)
    assert_one_line_error(r, "--out", str(out))
    assert f.read_text() == "x"


def test_run_negative_seed_is_a_typed_error(tmp_path):
    out = tmp_path / "neg"
    r = cli("run", _episode_yaml(tmp_path), "--set", "seed=-1", "--out", out, fakes=True)
    assert_one_line_error(r, "seed", "greater than or equal to 0")
    assert not out.exists()  # refused before anything was written


# ----------------------------------------------------------------------------- ablate
@pytest.mark.parametrize("where", ["file", "under_file", "unwritable"])
def test_ablate_out_at_a_file_is_a_typed_error(tmp_path, where):
    f = tmp_path / "afile"
    f.write_text("x")
    out = {"file": f, "under_file": f / "sub", "unwritable": None}[where]
    out = _unwritable(tmp_path) if out is None else out
    r = cli("ablate", _sweep_yaml(tmp_path), "--out", out)
    assert_one_line_error(r, "--out", str(out))
    assert f.read_text() == "x"


@pytest.mark.parametrize("override, words", [
    ("seeds=[]", ("seeds", "at least 1")),
    ("seeds=[-1]", ("seeds", "greater than or equal to 0")),
    ("seeds=[1, 1]", ("seeds", "distinct")),
    ("poses.explicit=[]", ("poses.explicit", "at least 1")),
    ("plugin_modules=[no_such_plugin_module_x]", ("plugin_modules", "no_such_plugin_module_x")),
    ("plugin_modules=[no_such_plugin_file.py]", ("plugin_modules", "no_such_plugin_file.py")),
])
def test_ablate_bad_sweep_values_are_typed_errors(tmp_path, override, words):
    out = tmp_path / "o"
    r = cli("ablate", _sweep_yaml(tmp_path), "--out", out, "--set", override)
    assert_one_line_error(r, *words)
    assert not (out / "results.jsonl").exists()


@pytest.mark.parametrize("flags, words", [
    (("--executor", "foo"), ("--executor", "unknown executor 'foo'", "local, ray")),
    (("--workers", "-1"), ("--workers", "executor.workers", "greater than or equal to 0")),
])
def test_ablate_bad_executor_flags_are_typed_errors(tmp_path, flags, words):
    r = cli("ablate", _sweep_yaml(tmp_path), "--out", tmp_path / "o", *flags)
    line = assert_one_line_error(r, *words)
    assert "pydantic" not in line


@pytest.mark.parametrize("override, key, belongs", [
    ("episode.seed=5", "episode.seed", "seeds:"),
    ("episode.scenario.hole_pose=[0.55, 0.0, 0.0]", "episode.scenario.hole_pose", "poses:"),
    ("variants.A.seed=5", "variants.A.seed", "seeds:"),
    ("variants.A.scenario.hole_pose=[0.55, 0.0, 0.0]", "variants.A.scenario.hole_pose",
     "poses:"),
    ("variants.A.scenario.geometry=fake_square", "variants.A.scenario.geometry", "geometries:"),
])
def test_ablate_overrides_the_sweep_replaces_are_refused(tmp_path, override, key, belongs):
    out = tmp_path / "o"
    r = cli("ablate", _sweep_yaml(tmp_path), "--out", out, "--set", override)
    assert_one_line_error(r, key, "replaced by the sweep", belongs)
    assert not (out / "results.jsonl").exists()


# ----------------------------------------------------------------------------- report
def test_report_skips_a_truncated_particles_file_with_one_warning(tmp_path):
    from bctoolkit.experiments.ablation import load_sweep, run_sweep
    from bctoolkit.experiments.executors import LocalExecutor

    sweep, base_dir = load_sweep(_sweep_yaml(tmp_path, seeds=(0, 1)))
    out = tmp_path / "sw"
    ex = LocalExecutor(LocalExecutor.Config(start_method="inline"))
    assert run_sweep(sweep, out, base_dir, executor=ex, progress=False)["ok"] == 2
    bad = next(out.glob("episodes/*_s0_*/particles.npz"))  # the report's example episode
    bad.write_bytes(bad.read_bytes()[:100])
    r = cli("report", out)
    assert r.returncode == 0, r.stderr[-3000:]
    assert "Traceback" not in r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("warning: ") and str(bad) in lines[0], lines
    for name in ("report.md", "table1.csv", "headline.json", "fig4_convergence.png",
                 "belief_depth.png", "fig6_probes_insertion.png"):
        assert (out / name).is_file(), name  # the other episode's particles draw the belief


# ----------------------------------------------------------------------------- bench
def test_bench_never_runs_a_script_from_the_working_directory(tmp_path):
    (tmp_path / "bench").mkdir()
    marker = tmp_path / "ran"
    (tmp_path / "bench" / "planted.py").write_text(
        f"open({str(marker)!r}, 'w').write('ran')\n")
    r = cli("bench", "planted", cwd=tmp_path)
    assert_one_line_error(r, "unknown benchmark 'planted'")
    assert not marker.exists()


@pytest.mark.parametrize("name, text", [("jobs.json", '[{"key": "ab'),
                                        ("sweep.yaml", "report: [\n")])
def test_report_unreadable_sweep_side_file_is_a_typed_error(tmp_path, name, text):
    from bctoolkit.core.errors import ConfigError
    from bctoolkit.experiments.report import load

    (tmp_path / "results.jsonl").write_text("")
    (tmp_path / name).write_text(text)
    with pytest.raises(ConfigError, match=f"{name} is unreadable.*bctoolkit ablate"):
        load(tmp_path)
