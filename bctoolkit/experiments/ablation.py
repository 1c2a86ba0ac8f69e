"""Ablation sweeps: named variants × geometries × hole poses × inference seeds.

A sweep YAML (see ``configs/demo.yaml``)::

    name: demo
    base: episode.yaml          # episode config the variants modify (path relative to this file)
    episode: {budget: {probes: 4}}   # overrides of the base for every variant
    variants:                   # method label -> episode sections it sets
      BC-IG:   {estimator: {kind: smc}, policy: {kind: info_gain}}
      BC-IG (paper): {preset: presets/paper.yaml, policy: {kind: info_gain}}  # paper as written
      BCv-SMC: {estimator: {kind: smc}, vision_only: true}    # vision phase only
      Man-UKF: {estimator: {kind: manifold_ukf}, policy: {kind: map}}
    geometries: [rectangle_teeth, {kind: ellipse_teeth}]
    poses: {count: 3, seed: 2026}   # hole poses sampled in the prior bounds (or `explicit:`)
    seeds: [0, 1]               # inference seeds (episode seed: world, estimator, policy)
    executor: {kind: local, workers: 2}
    protocol: {tuning: {pose_seed: 7, count: 5, seeds: [100, 101]}}

Each episode's resolved config is hashed (:func:`store.config_key`); finished episodes are
appended durably to ``results.jsonl`` and skipped when the same command runs again, so an
interrupted sweep resumes where it stopped. A failing episode is recorded with its error and
traceback and does not stop the sweep (it is retried on the next run unless
``retry_failed: false``; a method's "not available here" refusals only with
``retry_unavailable: true``).
"""

from __future__ import annotations

import copy
import importlib
import importlib.util
import json
import math
import os
import re
import socket
import sys
import time
import traceback
from pathlib import Path
from typing import Annotated, Literal

import numpy as np
from pydantic import Field, field_validator

from bctoolkit.core.config import (
    EpisodeConfig,
    Plugin,
    StrictModel,
    apply_overrides,
    build,
    dump_yaml,
    load_yaml,
    merge_layers,
    parse_overrides,
    validate,
)
from bctoolkit.core.errors import ConfigError, WorkspaceError
from bctoolkit.core.interfaces import Closable
from bctoolkit.experiments.executors import in_worker, retire_worker
from bctoolkit.experiments.holdout import read_manifest, sweep_manifest, write_manifest
from bctoolkit.experiments.presets import apply_preset, load_preset
from bctoolkit.experiments.store import ResultsStore, SweepLock, config_key, to_jsonable

__all__ = ["SweepConfig", "expand", "run_sweep", "cli_ablate", "load_sweep", "sample_poses",
           "run_job", "SWEEP_FILE", "method_configs", "step_records"]

SWEEP_FILE = "sweep.yaml"
JOBS_FILE = "jobs.json"
STEP_KEYS = ("index", "phase", "frame", "probe", "add_s_m", "add_m", "pos_err_m", "rot_err_rad",
             "rot_err_sym_rad", "in_contact", "action", "update_s", "select_s")


# ----------------------------------------------------------------------------- schema
class PosesConfig(StrictModel):
    """Ground-truth hole poses: ``count`` sampled uniformly in ``center ± (half_xy, half_theta)``
    (centre = the base episode's prior-bounds centre) from ``seed``, or ``explicit`` poses."""

    count: int = Field(3, ge=1)
    seed: int = 2026
    half_xy: float | None = Field(None, gt=0, description="m; default 0.8 × the prior's half_xy")
    half_theta: float = Field(math.pi, gt=0, le=math.pi)
    explicit: list[list[float]] | None = Field(
        None, min_length=1, description="explicit [[x, y, theta], ...] (overrides count/seed)")

    @field_validator("explicit")
    @classmethod
    def _three(cls, v):
        if v is not None:
            for p in v:
                if len(p) != 3 or not all(math.isfinite(float(x)) for x in p):
                    raise ValueError("each pose is [x (m), y (m), theta (rad)]")
        return v


class TuningConfig(StrictModel):
    """Poses and seeds reserved for tuning (disjoint from the table's)."""

    pose_seed: int = 7
    count: int = Field(5, ge=0)
    seeds: list[int] = Field(default_factory=lambda: [100, 101, 102])
    note: str = ""


class ProtocolConfig(StrictModel):
    tuning: TuningConfig | None = Field(
        None, description="the tuning set this sweep declares (poses, seeds); null: none "
                          "declared, and the report prints no declaration")
    tuning_manifests: list[str] = Field(
        default_factory=list,
        description="manifest.json files (or sweep directories) of the tuning sweeps; the "
                    "report's hold-out check compares this sweep's scenarios to theirs "
                    "(a relative path is relative to the sweep file's directory)")


class ReportConfig(StrictModel):
    ours: str = "BC-IG"
    vision_baseline: str = "BCv-SMC"
    parametric: str = "Man-UKF"
    others: list[str] = Field(default_factory=lambda: ["GTSAM", "ICP"])
    map_variant: str = "BC-MAP"
    ts_variant: str = Field("BC-TS", description="the Thompson-sampling variant (Fig. 6 claims)")
    paper_variant: str = Field(
        "BC-IG (paper)", description="the variant run with the paper preset: the report lists "
        "every method's resolved-config differences from it")
    example_geometry: str | None = None
    insert_target: float = 0.9
    reduction_target: float = 0.3
    probes_threshold_mm: float = Field(
        2.0, gt=0, description="ADD-S threshold of the probes-to-threshold figure (paper: 2 mm)")
    belief_steps: list[int] | None = Field(
        None, description="measurement indices of the belief-over-depth figure "
                          "(default: after vision, last)")
    confidence: float = Field(0.95, gt=0, lt=1, description="level of every interval")
    bootstrap_resamples: int = Field(9999, ge=100, description="bootstrap resamples")
    bootstrap_seed: int = Field(0, ge=0, description="seed of the report's bootstrap")


class SweepConfig(StrictModel):
    name: str = "sweep"
    base: str | dict | None = None
    episode: dict = Field(default_factory=dict)
    variants: dict[str, dict] = Field(..., min_length=1)
    geometries: list[str | dict] | None = None
    poses: PosesConfig = Field(default_factory=PosesConfig)
    seeds: list[Annotated[int, Field(ge=0)]] = Field(
        default_factory=lambda: [0], min_length=1,
        description="inference seeds (each episode's `seed`), distinct, >= 0")
    executor: Plugin("executor") = Field(default_factory=lambda: {"kind": "local"})
    record: bool = Field(False, description="write each episode's HDF5 recording")
    figures: bool = Field(False, description="per-episode figures (the report draws its own)")
    particles_k: int = Field(64, ge=0, description="top-K particles kept per step")
    step_log: Literal["full", "compact"] = Field(
        "full", description="per-step records in results.jsonl: 'full' (errors, actions, "
        "timings, belief spreads) or 'compact' (index, phase, frame, probe and the errors, "
        "4 significant digits)")
    keep_episode_dirs: bool = True
    plugin_modules: list[str] = Field(
        default_factory=list,
        description="modules or .py files to import in every worker (user plugins)")
    retry_failed: bool = True
    retry_unavailable: bool = Field(
        False, description="also retry the episodes of a method that refused as not available "
        "here (NotAvailableError: a missing GPU, package or weights); false: its 'not run' "
        "records stand until you install what it names and set this true")
    episode_timeout_s: float | None = Field(
        1800.0, gt=0,
        description="wall-clock limit per episode (a hung episode is failed); null: none")
    protocol: ProtocolConfig = Field(default_factory=ProtocolConfig)
    report: ReportConfig = Field(default_factory=ReportConfig)

    @field_validator("seeds")
    @classmethod
    def _distinct_seeds(cls, v):
        if len(set(v)) != len(v):
            raise ValueError("the seeds must be distinct")
        return v

    @field_validator("episode")
    @classmethod
    def _episode_keeps_sweep_keys(cls, v):
        _refuse_sweep_keys(v, "episode.", SWEEP_SET_KEYS[:2])
        return v

    @field_validator("variants")
    @classmethod
    def _variants_keep_sweep_keys(cls, v):
        for method, variant in v.items():
            _refuse_sweep_keys(variant, f"variants.{method}.", SWEEP_SET_KEYS)
        return v


SWEEP_SET_KEYS = (  # episode keys that the sweep itself sets, and where they belong
    (("seed",), "every episode's seed comes from the sweep's `seeds:` list (e.g. seeds: [0, 1])"),
    (("scenario", "hole_pose"), "every hole pose comes from the sweep's `poses:` "
                                "(count/seed sampled in the prior bounds, or "
                                "explicit: [[x, y, theta], ...])"),
    (("scenario", "geometry"), "every geometry comes from the sweep's `geometries:` list"),
)


def _refuse_sweep_keys(section: dict, prefix: str, keys) -> None:
    """Raise (ValueError, for pydantic) if ``section`` sets a key the sweep replaces."""
    for path, belongs in keys:
        node = section
        for part in path:
            node = node.get(part, _ABSENT) if isinstance(node, dict) else _ABSENT
        if node is not _ABSENT:
            raise ValueError(f"{prefix}{'.'.join(path)} would be replaced by the sweep: "
                             f"{belongs}; remove it here")


_ABSENT = object()


def load_sweep(path, overrides: list[str] | None = None) -> tuple[SweepConfig, Path]:
    p = Path(path)
    data = apply_overrides(load_yaml(p), parse_overrides(overrides))
    return validate(SweepConfig, data), p.resolve().parent


# ----------------------------------------------------------------------------- expansion
def import_plugin_modules(mods: list[str], base_dir: str | Path | None = None) -> None:
    """Import user plugin modules (dotted names, or paths to .py files, relative to
    ``base_dir``) so they register. This runs their code: see the README's "Security"."""
    for m in mods:
        try:
            if m.endswith(".py"):
                _import_file(m, base_dir)
            else:
                importlib.import_module(m)
        except ConfigError:
            raise
        except ModuleNotFoundError as e:
            if e.name is None or not (m == e.name or m.startswith(e.name + ".")):
                raise ConfigError(f"plugin_modules: importing {m!r} failed: "
                                  f"ModuleNotFoundError: {e}") from None
            raise ConfigError(f"plugin_modules: no module named {m!r} on sys.path; install it, "
                              f"or give the path of a .py file") from None
        except Exception as e:  # noqa: BLE001 - the user's module is broken: say which, how
            raise ConfigError(f"plugin_modules: importing {m!r} failed: "
                              f"{type(e).__name__}: {e}") from None


def _import_file(m: str, base_dir) -> None:
    """Import the .py file ``m`` (relative to ``base_dir``) as a module named by its stem."""
    path = Path(m)
    if not path.is_absolute() and base_dir is not None:
        path = Path(base_dir) / path
    if not path.is_file():
        raise ConfigError(f"plugin_modules: no such file {str(path)!r} (from {m!r}; a relative "
                          f"path is relative to the sweep file's directory)")
    name = path.stem
    if name in sys.modules:
        return
    spec = importlib.util.spec_from_file_location(name, path)
    if spec is None or spec.loader is None:
        raise ConfigError(f"plugin_modules: cannot import {m!r} ({path} is not a Python file)")
    mod = importlib.util.module_from_spec(spec)
    sys.modules[name] = mod
    try:
        spec.loader.exec_module(mod)
    except BaseException:
        del sys.modules[name]  # a half-imported module must not look imported to a retry
        raise


def _base_episode(sweep: SweepConfig, base_dir: Path) -> dict:
    base = sweep.base
    if base is None:
        data: dict = {}
    elif isinstance(base, str):
        p = Path(base)
        data = load_yaml(p if p.is_absolute() else base_dir / p)
    else:
        data = copy.deepcopy(base)
    return merge_layers(data, sweep.episode) if sweep.episode else data


def sample_poses(center, half_xy: float, half_theta: float, count: int, seed: int) -> np.ndarray:
    """(count, 3) hole poses uniform in center ± (half_xy, half_xy, half_theta), rounded to
    1 µm / 1 µrad so that they print and hash the same everywhere."""
    rng = np.random.default_rng(np.random.SeedSequence(int(seed)))
    c = np.asarray(center, dtype=np.float64)
    lo = c - np.array([half_xy, half_xy, half_theta])
    hi = c + np.array([half_xy, half_xy, half_theta])
    P = rng.uniform(lo, hi, size=(int(count), 3))
    P[:, 2] = np.pi - np.mod(np.pi - P[:, 2], 2 * np.pi)
    return np.round(P, 6)


def table_poses(sweep: SweepConfig, base_cfg: EpisodeConfig) -> np.ndarray:
    pc = sweep.poses
    if pc.explicit is not None:
        return np.asarray(pc.explicit, dtype=np.float64)
    b = base_cfg.scenario.bounds
    half_xy = pc.half_xy if pc.half_xy is not None else 0.8 * b.half_xy
    return sample_poses(b.center, half_xy, min(pc.half_theta, b.half_theta), pc.count, pc.seed)


def tuning_poses(sweep: SweepConfig, base_cfg: EpisodeConfig) -> np.ndarray:
    t = sweep.protocol.tuning
    b = base_cfg.scenario.bounds
    pc = sweep.poses
    half_xy = pc.half_xy if pc.half_xy is not None else 0.8 * b.half_xy
    if t is None or t.count == 0:
        return np.zeros((0, 3))
    return sample_poses(b.center, half_xy, min(pc.half_theta, b.half_theta), t.count, t.pose_seed)


def _safe(s: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.+-]+", "_", s)


def expand(sweep: SweepConfig, base_dir: str | Path = ".",
           out_dir: str | Path | None = None) -> list[dict]:
    """The sweep's jobs: one plain-data dict per episode, with its resolved config and key."""
    base_dir = Path(base_dir)
    base = _base_episode(sweep, base_dir)
    base_cfg = validate(EpisodeConfig, base)
    poses = table_poses(sweep, base_cfg)
    geoms = sweep.geometries if sweep.geometries else [base_cfg.scenario.geometry.model_dump()]
    jobs = []
    for method, variant in sweep.variants.items():
        v = copy.deepcopy(variant)
        vision_only = bool(v.pop("vision_only", False))
        vbase = _with_preset(base, v.pop("preset", None), method, base_dir)
        for gi, g in enumerate(geoms):
            gspec = {"kind": g} if isinstance(g, str) else dict(g)
            template = _template(vbase, v, method, gspec, vision_only, sweep.seeds[0], poses[0])
            gname = json.loads(template)["scenario"]["geometry"]["kind"]
            for pi, pose in enumerate(poses):
                for seed in sweep.seeds:
                    resolved = json.loads(template)
                    resolved["seed"] = int(seed)
                    resolved["scenario"]["hole_pose"] = [float(x) for x in pose]
                    job = {"key": config_key(resolved), "method": method, "geometry": gname,
                           "geometry_index": gi, "pose_index": pi, "seed": int(seed),
                           "vision_only": vision_only, "config": resolved}
                    jobs.append(job | _job_options(sweep, job, base_dir, out_dir))
    _check_distinct(jobs)
    return jobs


def _with_preset(base: dict, preset: str | None, method: str, base_dir: Path) -> dict:
    """The base episode with a variant's ``preset:`` (a path relative to the sweep file)
    layered over it; the base itself without one."""
    if preset is None:
        return base
    data = load_preset(preset, base_dir)
    try:
        _refuse_sweep_keys(data, f"variant {method!r}: preset {preset}: ", SWEEP_SET_KEYS)
    except ValueError as e:
        raise ConfigError(str(e)) from None
    return apply_preset(base, data)


def _template(base: dict, variant: dict, method: str, gspec: dict, vision_only: bool,
              seed: int, pose) -> str:
    """The resolved episode config (JSON) of one (variant, geometry), validated once: poses
    and seeds only change two leaves."""
    data = merge_layers(base, variant)
    data = merge_layers(data, {"seed": int(seed), "name": method,
                               "scenario": {"geometry": gspec,
                                            "hole_pose": [float(x) for x in pose]}})
    if vision_only:
        data = merge_layers(data, {"budget": {"probes": 0}})
    try:
        return json.dumps(validate(EpisodeConfig, data).model_dump(mode="json"))
    except ConfigError as e:
        raise ConfigError(f"variant {method!r}, geometry {gspec.get('kind')!r}: {e}") from None


def _job_options(sweep: SweepConfig, job: dict, base_dir: Path, out_dir) -> dict:
    """What a worker needs besides the config: the episode directory, outputs, plugins."""
    ep_dir = None
    if out_dir is not None and sweep.keep_episode_dirs:
        name = (f"{_safe(job['method'])}_{_safe(job['geometry'])}_p{job['pose_index']:02d}"
                f"_s{job['seed']}_{job['key'][:8]}")
        ep_dir = str(Path(out_dir) / "episodes" / name)
    return {"episode_dir": ep_dir, "record": sweep.record, "figures": sweep.figures,
            "particles_k": sweep.particles_k, "step_log": sweep.step_log,
            "plugin_modules": list(sweep.plugin_modules),
            "timeout_s": sweep.episode_timeout_s, "plugin_base": str(base_dir.resolve())}


def _check_distinct(jobs: list[dict]) -> None:
    keys = [j["key"] for j in jobs]
    if len(set(keys)) != len(keys):
        dup = sorted({k for k in keys if keys.count(k) > 1})
        raise ConfigError(f"two jobs resolve to the same episode config ({dup[:3]}...); "
                          f"give every variant a different estimator/policy/budget")


# ----------------------------------------------------------------------------- worker side
_CODE_VERSION: str | None = None


def code_version() -> str:
    """``git describe``-like id of the bctoolkit source this process runs (``<hash>[-dirty]``,
    dirty = uncommitted changes under bctoolkit/), or the package version outside a checkout."""
    global _CODE_VERSION
    if _CODE_VERSION is None and os.environ.get("BCTOOLKIT_CODE_VERSION"):
        # e.g. the commit of a `git archive` snapshot
        _CODE_VERSION = os.environ["BCTOOLKIT_CODE_VERSION"]
    if _CODE_VERSION is None:
        import subprocess

        import bctoolkit

        root = Path(bctoolkit.__file__).resolve().parent.parent
        try:
            git = ["git", "-C", str(root)]
            h = subprocess.run([*git, "rev-parse", "--short", "HEAD"], capture_output=True,
                               text=True, timeout=10).stdout.strip()
            dirty = subprocess.run([*git, "diff", "--quiet", "HEAD", "--", "bctoolkit"],
                                   capture_output=True, timeout=10).returncode != 0
            version = getattr(bctoolkit, "__version__", "?")  # module introspection
            _CODE_VERSION = (h + ("-dirty" if dirty else "")) if h else version
        except Exception:  # noqa: BLE001 - no git: the package version
            _CODE_VERSION = str(getattr(bctoolkit, "__version__", "?"))
    return _CODE_VERSION


def _meta(job: dict) -> dict:
    return {k: job[k] for k in ("key", "method", "geometry", "pose_index", "seed", "vision_only")}


def run_job(job: dict) -> dict:
    """Run one episode job (in a worker); never raises (a Ctrl-C of a process that takes it
    excepted): anything the episode raises, ``SystemExit`` included, becomes an error record."""
    t0 = time.perf_counter()
    rec = _meta(job)
    rec.update(host=socket.gethostname(), pid=os.getpid(), episode_dir=job.get("episode_dir"),
               code=code_version())
    timeout = job.get("timeout_s")
    try:
        with _Alarm(_setup_limit(timeout), "importing the worker's modules"):
            import_plugin_modules(job.get("plugin_modules") or [], job.get("plugin_base"))
            from bctoolkit.experiments.episode import run_episode
        with _Alarm(timeout, log=_watchdog_log(job.get("episode_dir"))):
            cfg = validate(EpisodeConfig, job["config"])
            res = run_episode(cfg, job.get("episode_dir"), record=job.get("record", False),
                              figures=job.get("figures", False),
                              particles_k=job.get("particles_k", 64))
        rec.update(status="ok", summary=res.summary,
                   steps=step_records(res.steps, job.get("step_log", "full")))
    except BaseException as e:  # noqa: BLE001 - recorded, the sweep goes on
        if isinstance(e, KeyboardInterrupt) and not in_worker():  # the user's Ctrl-C
            raise
        if isinstance(e, EpisodeTimeout) or not isinstance(e, Exception):
            retire_worker()  # interrupted anywhere: this process's state is suspect
        rec.update(status="error", error=f"{type(e).__name__}: {e}",
                   traceback="".join(traceback.format_exception(e))[-8000:])
    rec["wall_s"] = time.perf_counter() - t0
    rec["finished_at"] = time.time()
    return to_jsonable(rec)


SETUP_TIMEOUT_S = 600.0  # s, least limit on a worker's imports (plugin modules, Drake)


def _setup_limit(timeout_s):
    """Wall-clock limit (s) on a job's imports: not the episode's, which they would eat on a
    fresh worker, but never less than it; None: none."""
    return None if not timeout_s else max(float(timeout_s), SETUP_TIMEOUT_S)


class EpisodeTimeout(TimeoutError):
    """An episode ran past the sweep's ``episode_timeout_s``."""


class _Alarm:
    """SIGALRM-based wall-clock limit in the calling (main) thread; a no-op elsewhere. Use as a
    context manager around what it limits (``what``: named in the error). In an executor's
    worker a watchdog also ends the process ``_grace(seconds)`` later if the alarm could not
    interrupt (native code), writing every thread's stack to the file ``log`` (else stderr)."""

    def __init__(self, seconds, what: str = "the episode", log: str | None = None):
        import signal
        import threading

        in_main = threading.current_thread() is threading.main_thread()
        self.on = bool(seconds) and hasattr(signal, "SIGALRM") and in_main  # platform check
        self.log = self.watchdog = None
        if not self.on:
            return
        self.seconds = float(seconds)
        name = "episode_timeout_s" if what == "the episode" else "the set-up limit"

        def handler(signum, frame):
            raise EpisodeTimeout(f"{what} exceeded {name} = {self.seconds:g} s")

        self.prev = signal.signal(signal.SIGALRM, handler)
        signal.setitimer(signal.ITIMER_REAL, self.seconds)
        if in_worker():
            self._arm_watchdog(log)

    def _arm_watchdog(self, log) -> None:
        import faulthandler

        if log is not None:
            Path(log).parent.mkdir(parents=True, exist_ok=True)
            self.log = open(log, "w")  # noqa: SIM115 - closed in cancel
        faulthandler.dump_traceback_later(self.seconds + _grace(self.seconds), exit=True,
                                          file=self.log if self.log is not None else sys.stderr)
        self.watchdog = True

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.cancel()

    def cancel(self):
        if self.on:
            import faulthandler
            import signal

            signal.setitimer(signal.ITIMER_REAL, 0)
            signal.signal(signal.SIGALRM, self.prev)
            if self.watchdog:
                faulthandler.cancel_dump_traceback_later()
            if self.log is not None:
                self.log.close()
                Path(self.log.name).unlink(missing_ok=True)
            self.on = False


def _watchdog_log(episode_dir) -> str | None:
    """Where a worker's watchdog writes the stacks of a hung episode: beside its directory."""
    return None if episode_dir is None else str(episode_dir) + ".watchdog.txt"


def _grace(seconds: float) -> float:
    """s a hung worker gets past its limit before the watchdog ends its process."""
    return max(5.0, 0.25 * seconds)


COMPACT_STEP_KEYS = ("index", "phase", "frame", "probe", "add_s_m", "add_m", "pos_err_m",
                     "rot_err_rad", "rot_err_sym_rad")


def step_records(steps: list[dict], mode: str = "full") -> list[dict]:
    """The per-step records an episode's results.jsonl line keeps (``step_log``): ``full``:
    :data:`STEP_KEYS` and the belief's spreads; ``compact``: :data:`COMPACT_STEP_KEYS`, floats
    to 4 significant digits (what the report's curves and probe counts read)."""
    if mode == "compact":
        return [{k: _sig4(s[k]) for k in COMPACT_STEP_KEYS if k in s} for s in steps]
    return [{k: s[k] for k in STEP_KEYS if k in s} | _belief_compact(s) for s in steps]


def _sig4(v):
    """A float to 4 significant digits (other values unchanged)."""
    if isinstance(v, float) and math.isfinite(v) and v != 0.0:
        return float(f"{v:.4g}")
    return v


def _belief_compact(step: dict) -> dict:
    b = step.get("belief") or {}
    keep = ("type", "ess", "position_spread_m", "yaw_spread_rad", "entropy")
    return {"belief": {k: b[k] for k in keep if k in b}}


# ----------------------------------------------------------------------------- driver
def run_sweep(sweep: SweepConfig, out_dir: str | Path, base_dir: str | Path = ".", executor=None,
              progress: bool = True, on_record=None) -> dict:
    """Run (or resume) a sweep into ``out_dir``; returns counts. ``on_record(rec)`` is called
    after each record is durably stored (tests use it to interrupt). One sweep at a time may
    run in ``out_dir`` (:class:`store.SweepLock`; another raises SweepLockedError)."""
    out = Path(out_dir)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as e:  # a file there or above, no permission
        raise WorkspaceError(f"cannot use {out} as the sweep directory: {e.strerror}; "
                             f"give --out a directory path you can write") from None
    with SweepLock(out):
        return _run_locked(sweep, out, base_dir, executor, progress, on_record)


def _run_locked(sweep: SweepConfig, out: Path, base_dir, executor, progress, on_record) -> dict:
    """:func:`run_sweep` in its locked directory."""
    import_plugin_modules(sweep.plugin_modules, base_dir)
    for m in sweep.protocol.tuning_manifests:  # before any episode: a missing one fails now
        read_manifest(_relative_to(Path(base_dir), m))
    jobs = expand(sweep, base_dir, out)
    _write_sweep_files(out, sweep, base_dir, jobs)
    store = ResultsStore(out)
    todo = _scenario_major(sweep, jobs, store.finished_keys(
        include_failed=not sweep.retry_failed, include_unavailable=not sweep.retry_unavailable))
    ex = executor if executor is not None else build("executor", sweep.executor)
    tracker = _Progress(sweep.name, len(jobs), len(jobs) - len(todo), progress)
    results = ex.map_unordered(run_job, todo)
    with store:
        try:
            for job, res in results:
                rec = _error_record(job, res) if isinstance(res, BaseException) else res
                store.append(rec)
                tracker.add(job, rec)
                if on_record is not None:
                    on_record(rec)
        finally:
            if isinstance(results, Closable):  # stop the executor now (Ctrl-C, a failing callback)
                results.close()
            tracker.close()
    return tracker.counts


def _write_sweep_files(out: Path, sweep: SweepConfig, base_dir, jobs: list[dict]) -> None:
    """``sweep.yaml`` (the resolved sweep), ``jobs.json`` (this sweep's jobs: the report
    counts only these, by complete scenario) and ``manifest.json`` (its scenarios, for the
    report's hold-out check: :mod:`bctoolkit.experiments.holdout`)."""
    (out / SWEEP_FILE).write_text(dump_yaml(_sweep_dump(sweep, base_dir, jobs)))
    tmp = out / (JOBS_FILE + ".tmp")
    tmp.write_text(json.dumps([_meta(j) | {"geometry_index": j["geometry_index"]} for j in jobs]))
    tmp.replace(out / JOBS_FILE)
    write_manifest(out, sweep_manifest(sweep.name, jobs))


def _scenario_major(sweep: SweepConfig, jobs: list[dict], done: set[str]) -> list[dict]:
    """The jobs not done yet in scenario-major order (seed, pose, geometry, then method): a
    sweep stopped early holds complete method comparisons on the scenarios it reached."""
    methods = list(sweep.variants)
    seeds = list(sweep.seeds)

    def scenario(i):
        j = jobs[i]
        return (seeds.index(j["seed"]), j["pose_index"], j["geometry_index"],
                methods.index(j["method"]))

    return [jobs[i] for i in sorted(range(len(jobs)), key=scenario) if jobs[i]["key"] not in done]


def _error_record(job: dict, exc: BaseException) -> dict:
    """The record of a job whose worker raised (or died) instead of returning a record."""
    rec = _meta(job)
    rec.update(status="error", error=f"{type(exc).__name__}: {exc}",
               traceback="".join(traceback.format_exception(exc))[-8000:],
               episode_dir=job.get("episode_dir"), finished_at=time.time())
    return to_jsonable(rec)


class _Progress:
    """A sweep's counts (total, skipped, ok, failed) and, when ``show``, a progress bar on
    stderr that also prints each failure."""

    def __init__(self, name: str, total: int, skipped: int, show: bool):
        self.counts = {"total": total, "skipped": skipped, "ok": 0, "failed": 0}
        self.bar = None
        if show:
            from tqdm import tqdm

            self.bar = tqdm(total=total, initial=skipped, desc=name, unit="ep",
                            dynamic_ncols=True, file=sys.stderr, smoothing=0.1)
            self.bar.set_postfix(failed=0, skipped=skipped)

    def add(self, job: dict, rec: dict) -> None:
        if rec.get("status") == "ok":
            self.counts["ok"] += 1
        else:
            self.counts["failed"] += 1
            if self.bar is not None:
                self.bar.write(f"[{job['method']} {job['geometry']} p{job['pose_index']} "
                               f"s{job['seed']}] failed: {rec.get('error', '?')[:200]}")
        if self.bar is not None:
            self.bar.update(1)
            self.bar.set_postfix(failed=self.counts["failed"], skipped=self.counts["skipped"])

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def _sweep_dump(sweep: SweepConfig, base_dir, jobs) -> dict:
    d = sweep.model_dump(mode="json")
    base_cfg = validate(EpisodeConfig, _base_episode(sweep, Path(base_dir)))
    d["resolved"] = {
        "table_poses": table_poses(sweep, base_cfg).tolist(),
        "tuning_poses": tuning_poses(sweep, base_cfg).tolist(),
        "methods": list(sweep.variants),
        "vision_only": [m for m, v in sweep.variants.items() if v.get("vision_only")],
        "num_jobs": len(jobs),
        # one resolved episode config per method (its first job): the report's "what ran"
        "method_configs": method_configs(jobs),
        "tuning_manifests": [str(_relative_to(Path(base_dir), m))
                             for m in sweep.protocol.tuning_manifests],
    }
    return to_jsonable(d)


def _relative_to(base_dir: Path, path: str) -> Path:
    """``path`` made absolute against the sweep file's directory."""
    p = Path(path)
    return p if p.is_absolute() else (base_dir / p).resolve()


def method_configs(jobs: list[dict]) -> dict[str, dict]:
    """One resolved episode config per method: its first job's (``expand``'s jobs)."""
    out: dict[str, dict] = {}
    for j in jobs:
        if "config" in j:
            out.setdefault(j["method"], j["config"])
    return out


def _with_executor_flags(sweep: SweepConfig, executor: str | None, address: str | None,
                         workers: int | None) -> SweepConfig:
    """The sweep with ``--executor`` / ``--address`` / ``--workers`` applied to its executor
    section, validated (a typed error names the flag)."""
    ex_cfg = sweep.executor.model_dump()
    if executor is not None and executor != ex_cfg.get("kind"):
        ex_cfg = {"kind": executor}
    if address is not None:
        if ex_cfg.get("kind") != "ray":
            ex_cfg = {"kind": "ray"}
        ex_cfg["address"] = address
    if workers is not None:
        ex_cfg["workers" if ex_cfg.get("kind") == "local" else "num_cpus"] = int(workers)
    flags = [f for f, v in (("--executor", executor), ("--address", address),
                            ("--workers", workers)) if v is not None]
    if not flags:
        return sweep
    try:
        return validate(SweepConfig, sweep.model_dump(mode="json") | {"executor": ex_cfg})
    except ConfigError as e:
        raise ConfigError(f"{' / '.join(flags)}: {e}") from None


def cli_ablate(config_path, overrides: list[str], out_dir, executor: str | None = None,
               address: str | None = None, workers: int | None = None) -> Path:
    """``bctoolkit ablate CONFIG [--set ...] [--out DIR] [--executor local|ray] [--address A]
    [--workers N]``: run or resume the sweep, then write the report."""
    import typer

    sweep, base_dir = load_sweep(config_path, overrides)
    sweep = _with_executor_flags(sweep, executor, address, workers)
    out = Path(out_dir) if out_dir is not None else Path("runs") / sweep.name
    from bctoolkit.experiments.episode import ensure_writable_dir

    ensure_writable_dir(out, "--out")
    try:
        counts = run_sweep(sweep, out, base_dir)
    except KeyboardInterrupt:
        n = len(ResultsStore(out).finished_keys(include_failed=True))
        typer.echo(f"\ninterrupted: {n} episodes are stored in {out / 'results.jsonl'}; "
                   f"run the same command again to resume", err=True)
        raise typer.Exit(130) from None
    typer.echo(f"{sweep.name}: {counts['ok']} episodes run, {counts['skipped']} already done, "
               f"{counts['failed']} failed, {counts['total']} in the sweep; "
               f"results in {out / 'results.jsonl'}")
    from bctoolkit.experiments import report

    path = report.write_report_warning_lines(out)
    typer.echo(f"report: {path}")
    report.exit_if_holdout_failed(out)
    return path
