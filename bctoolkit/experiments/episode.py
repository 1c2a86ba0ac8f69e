"""One episode: vision phase, contact phase, insertion; metrics against ground truth.

The runner is the only code that sees ground truth (``adapter.ground_truth()``), and only to
score the estimates. The flow reads like the paper's protocol:

1. build the task model, the estimator and the policy, then the world adapter, from the config;
   separate random streams for world, estimator and policy (``SeedSequence(seed).spawn``);
2. ``estimator.reset(bounds, rng)`` (measurement index 0, the prior);
3. vision phase: γ = ``vision.frames`` depth frames, robot still;
4. contact phase (skipped for vision-only estimators or ``budget.probes = 0``): the policy
   picks a probe from the candidate set, the world probes, the estimator updates; until the
   probe budget or the policy's stopping criterion;
5. insertion at ``estimator.estimate()``; after a failure, up to ``insert.max_attempts`` in
   all with ``insert.recovery`` (:mod:`bctoolkit.experiments.insertion`).

After every measurement the estimate is scored (ADD-S, ADD, position error, geodesic and
symmetry-aware rotation error) and the belief summarised (ESS, spreads, entropy).

Outputs (``out_dir``): ``resolved_config.yaml``, ``episode.json`` (the steps), ``summary.json``,
``particles.npz`` (top-K particles per step with their errors, the last vision depth image,
for the report's figures), the HDF5 recording when the world supports it, and figures.
"""

from __future__ import annotations

import json
import math
import os
import time
import traceback
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path

import numpy as np

from bctoolkit.core.belief import ParticleBelief
from bctoolkit.core.config import EpisodeConfig, build, load_config, write_resolved
from bctoolkit.core.errors import ConfigError
from bctoolkit.core.interfaces import Closable, HasCandidates, HasStopTest, HasWorldDraw
from bctoolkit.core.task import TaskModel
from bctoolkit.experiments.insertion import insert_with_recovery
from bctoolkit.experiments.store import to_jsonable
from bctoolkit.experiments.summary import (
    Scorer,
    belief_stats,
    episode_summary,
    probe_summary,
    seed_streams,
)
from bctoolkit.policies.base import candidate_actions
from bctoolkit.policies.modes import mode_stop_test

__all__ = ["EpisodeResult", "run_episode", "cli_run", "prepare_out_dir", "ensure_writable_dir",
           "EPISODE_OUTPUTS"]


@dataclass
class EpisodeResult:
    summary: dict
    steps: list[dict]
    out_dir: Path | None = None
    particles: dict = field(default_factory=dict, repr=False)


# ----------------------------------------------------------------------------- the episode
def run_episode(cfg: EpisodeConfig, out_dir: str | Path | None = None, *, record: bool = True,
                figures: bool = True, particles_k: int = 64, log=None,
                observer=None) -> EpisodeResult:
    """Run one episode; write its outputs under ``out_dir`` (if given) and return them.

    ``particles_k``: how many of the highest-weight particles are kept per step for figures.
    ``log``: optional callable(str) for progress lines. ``observer``: optional callable
    called after each measurement (see ``_Episode.notify``), e.g. a live 3-D view.
    """
    t_start = time.perf_counter()
    out = Path(out_dir) if out_dir is not None else None
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
        write_resolved(cfg, out)
    episode = _Episode(cfg, log, observer)
    try:
        episode.start_scoring(out / "recording.h5" if record and out is not None else None,
                              particles_k)
        belief = episode.prior()
        belief = episode.vision_phase(belief)
        num_probes, stop_reason = episode.contact_phase(belief)
        estimate, insertion = episode.insertion()
    finally:
        episode.close()
    summary = episode_summary(cfg, episode.steps, episode.true_pose, estimate, insertion,
                              num_probes, stop_reason, episode.timings,
                              time.perf_counter() - t_start)
    summary.update(probe_summary(cfg, num_probes, episode.stop_info))
    if episode.world_draw is not None:
        summary["world"] = to_jsonable(episode.world_draw)
    result = EpisodeResult(summary, episode.steps, out, episode.particle_log.arrays())
    if out is not None:
        _write_outputs(result, episode.recording, figures,
                       title=f"{cfg.name}: {summary['geometry']}")
    return result


class _Episode:
    """One running episode: its plugins and world, the scoring against the ground truth, and
    the steps (one per measurement) and timings [s] recorded so far."""

    def __init__(self, cfg: EpisodeConfig, log=None, observer=None):
        self._t_build = time.perf_counter()
        self.cfg = cfg
        self.observer = observer
        self.say = log or (lambda s: None)
        self.rngs = seed_streams(cfg.seed)
        self.timings: dict[str, float] = {}
        self.steps: list[dict] = []
        self.stop_info: dict = {}  # the stop test's figures when the contact phase ended
        self.recording: _Recording | None = None
        self.task = TaskModel.from_config(cfg.scenario)
        # estimator and policy first: one that refuses to run here fails before the world is built
        self.estimator = build("estimator", cfg.estimator, self.task)
        self.policy = build("policy", cfg.policy, self.task)
        self.policy.bind(self.estimator)
        self.adapter = build("adapter", cfg.scenario.world, cfg.scenario, self.task,
                             self.rngs["world"])
        #: the world's per-scenario draw (profile, as-built deviations), when it has one
        self.world_draw = (self.adapter.world_draw if isinstance(self.adapter, HasWorldDraw)
                           else None)

    def _add_time(self, name: str, dt: float) -> None:
        self.timings[name] = self.timings.get(name, 0.0) + dt

    def _tic(self, name: str, t0: float) -> None:
        self._add_time(name, time.perf_counter() - t0)

    def start_scoring(self, recording_path: Path | None, particles_k: int) -> None:
        """Wrap the world in a recorder (if ``recording_path``), read the ground truth
        (x, y, θ) [m, rad] and set up the scorer and the particle log."""
        if recording_path is not None:
            self.adapter, self.recording = _open_recorder(self.adapter, recording_path, self.cfg)
            if self.recording is not None and self.world_draw is not None:
                self.recording.recorder.f.attrs["world_draw_json"] = json.dumps(
                    to_jsonable(self.world_draw))
        self.true_pose = np.asarray(self.adapter.ground_truth(), dtype=np.float64).reshape(3)
        self.scorer = Scorer(self.task.geometry, self.task.hole_z, self.rngs["metrics"])
        self.symmetry_order = max(1, len(self.scorer.symmetry))
        self._tic("build_s", self._t_build)
        self.particle_log = _ParticleLog(particles_k, self.scorer, self.true_pose)

    def score(self, phase: str, **extra):
        """Score the current estimate against the truth and record the step; returns the
        belief."""
        t0 = time.perf_counter()
        belief = self.estimator.belief()
        estimate = np.asarray(self.estimator.estimate(), dtype=np.float64).reshape(3)
        step = {"index": len(self.steps), "phase": phase}
        step.update(self.scorer.one(estimate, self.true_pose))
        step["estimate"] = estimate
        step["belief"] = belief_stats(belief, self.symmetry_order, self.true_pose)
        step.update(extra)
        self.steps.append(to_jsonable(step))
        self.particle_log.add(belief)
        self._tic("metrics_s", t0)
        self.notify(phase, belief, extra.get("action"), estimate)
        return belief

    def notify(self, phase: str, belief, action, estimate) -> None:
        """Per-step observer hook: ``observer(phase=, belief=, action= (3,) or None,
        estimate= (3,), truth= (3,), world=)`` after each update (``world``: the adapter,
        unwrapped from the recorder)."""
        if self.observer is not None:
            world = self.recording.adapter if self.recording is not None else self.adapter
            self.observer(phase=phase, belief=belief, action=action, estimate=estimate,
                          truth=self.true_pose, world=world)

    def prior(self):
        """Measurement index 0: the estimator's prior over the pose bounds."""
        t0 = time.perf_counter()
        self.estimator.reset(self.task.bounds, self.rngs["estimator"])
        self._tic("reset_s", t0)
        return self.score("prior")

    def vision_phase(self, belief):
        """γ = ``vision.frames`` depth frames with the robot still, one update each."""
        frames = self.cfg.vision.frames
        last_depth = None
        for frame in range(1, frames + 1):
            obs, t_obs = _timed(self.adapter.observe_depth)
            diag, t_update = _timed(self.estimator.update, obs)
            self._add_time("vision_obs_s", t_obs)
            self._add_time("vision_update_s", t_update)
            last_depth = obs
            belief = self.score("vision", frame=frame, obs_s=t_obs, update_s=t_update,
                                diag=_diag(diag))
            self.say(f"vision {frame}/{frames}: ADD-S {self.steps[-1]['add_s_m'] * 1e3:.2f} mm")
        self.particle_log.mark_vision(last_depth, self.task)
        return belief

    def contact_phase(self, belief) -> tuple[int, str]:
        """Probes until the budget or the stopping criterion; returns (probes taken, why the
        phase ended)."""
        if not self.estimator.uses_contact:
            return 0, "vision_only_estimator"
        if self.cfg.budget.probes == 0:
            return 0, "no_probe_budget"
        num_probes = 0
        for probe in range(1, self.cfg.budget.probes + 1):
            stop, self.stop_info = _should_stop(self.policy, self.estimator, belief, self.task,
                                                self.cfg.stop)
            if stop:
                return num_probes, "belief_concentrated"
            belief = self.probe(probe, belief)
            num_probes += 1
        self.stop_info = _should_stop(self.policy, self.estimator, belief, self.task,
                                      self.cfg.stop)[1]
        return num_probes, "budget"

    def probe(self, probe: int, belief):
        """One probe: the policy picks a ∈ A_dip, the world probes, the estimator updates."""
        t0 = time.perf_counter()
        candidates = _candidates(self.policy, belief, self.task)
        action = self.policy.select(belief, candidates, self.rngs["policy"])
        t_select = time.perf_counter() - t0
        obs, t_obs = _timed(self.adapter.probe, action)
        diag, t_update = _timed(self.estimator.update, obs, action)
        for name, dt in (("select_s", t_select), ("probe_s", t_obs),
                         ("contact_update_s", t_update)):
            self._add_time(name, dt)
        belief = self.score("contact", probe=probe, action=action.as_array(),
                            in_contact=bool(obs.in_contact), stop_reason=obs.stop_reason.value,
                            num_candidates=len(candidates), select_s=t_select, obs_s=t_obs,
                            update_s=t_update, diag=_diag(diag))
        budget = self.cfg.budget.probes
        self.say(f"probe {probe}/{budget}: ADD-S {self.steps[-1]['add_s_m'] * 1e3:.2f} mm")
        return belief

    def insertion(self) -> tuple[np.ndarray, dict | None]:
        """The final estimate (3,), and the insertion there with its recovery attempts (when
        ``insert.enabled``; :func:`~bctoolkit.experiments.insertion.insert_with_recovery`)."""
        estimate = np.asarray(self.estimator.estimate(), dtype=np.float64).reshape(3)
        ic = self.cfg.insert
        if not ic.enabled:
            return estimate, None
        t0 = time.perf_counter()
        pitch = (float(self.task.geometry.clearance) if ic.spiral_pitch is None
                 else ic.spiral_pitch)
        res = insert_with_recovery(self.adapter, self.estimator, ic, pitch,
                                   lambda pose: self.scorer.one(pose, self.true_pose))
        self._tic("insert_s", t0)
        n = len(res["attempts"])
        self.say(f"insertion: {'success' if res['success'] else res.get('reason', 'failed')} "
                 f"after {n} attempt{'s' if n > 1 else ''} ({res['recovery']})")
        return estimate, res

    def close(self) -> None:
        """Release the world (and the recording); never masks the episode's own error."""
        if not isinstance(self.adapter, Closable):
            return
        try:
            self.adapter.close()
        except Exception:  # noqa: BLE001 - closing must not mask the episode's own error
            pass


def _timed(fn, *args):
    """(fn(*args), its wall time [s])."""
    t0 = time.perf_counter()
    res = fn(*args)
    return res, time.perf_counter() - t0


# ----------------------------------------------------------------------------- plugin glue
def _candidates(policy, belief, task: TaskModel) -> list:
    """The policy's finite candidate set A_dip (its own, else the policies package's)."""
    if isinstance(policy, HasCandidates):
        return list(policy.candidates(belief))
    return list(candidate_actions(belief, task))


def _should_stop(policy, estimator, belief, task: TaskModel, stop) -> tuple[bool, dict]:
    """The stopping criterion besides the budget, by ``stop.rule`` (a ``StopRuleConfig``):
    ``mode``, the mode-aware test (:func:`~bctoolkit.policies.modes.mode_stop_test`);
    ``policy``, the policy's (else the estimator's) own test, if any; ``none``, never.
    Returns (stop, the test's figures)."""
    if stop.rule == "mode":
        return mode_stop_test(belief, task, stop)
    if stop.rule == "policy":
        for obj in (policy, estimator):
            if isinstance(obj, HasStopTest):
                return bool(obj.should_stop(belief)), {}
    return False, {}


def _diag(d) -> dict:
    """The JSON-able part of an update's diagnostics (arrays of at most 16 entries)."""
    if not isinstance(d, dict):
        return {}
    return to_jsonable({k: v for k, v in d.items()
                        if not isinstance(v, np.ndarray) or v.size <= 16})


# ----------------------------------------------------------------------------- recording
class _Recording:
    """Records every observation and action of any adapter through the world's HDF5
    ``Recorder`` (``bctoolkit.sim.replay``), so ``replay`` can play the episode back."""

    def __init__(self, adapter, recorder):
        self.adapter, self.recorder = adapter, recorder
        self.path = recorder.path

    def observe_depth(self):
        obs = self.adapter.observe_depth()
        self.recorder.add_depth(obs)
        return obs

    def probe(self, action):
        obs = self.adapter.probe(action)
        self.recorder.add_probe(obs)
        return obs

    def insert(self, pose):
        res = self.adapter.insert(pose)
        self.recorder.add_insert(pose, res)
        return res

    def ground_truth(self):
        return self.adapter.ground_truth()

    def close(self):
        try:
            self.recorder.close()
        finally:
            self.adapter.close()


def _open_recorder(adapter, path: Path, cfg: EpisodeConfig):
    """Wrap the adapter in a recorder; returns (adapter, recording or None). Skipped when the
    world records by itself (``scenario.world.record`` set)."""
    if getattr(cfg.scenario.world, "record", None):  # only some world configs have the field
        return adapter, None
    try:
        from bctoolkit.sim.replay import Recorder
    except ImportError:
        return adapter, None
    rec = _Recording(adapter, Recorder(path, cfg.scenario, adapter.ground_truth()))
    return rec, rec


# ----------------------------------------------------------------------------- outputs
class _ParticleLog:
    """Top-K particles per step with their errors, for the convergence and belief figures."""

    ERRORS = ("add_s_m", "add_m", "pos_err_m", "rot_err_rad", "rot_err_sym_rad")

    def __init__(self, k: int, scorer: Scorer, true_pose: np.ndarray):
        self.k, self.scorer, self.true_pose = int(k), scorer, true_pose
        self.rows: list[dict] = []
        self.vision: dict = {}

    def add(self, belief) -> None:
        if self.k <= 0 or not isinstance(belief, ParticleBelief):
            self.rows.append({})
            return
        idx = belief.top_indices(self.k)
        poses, w = belief.poses[idx], belief.weights[idx]  # w: within the full belief
        errors = self.scorer.errors(poses, self.true_pose)  # the estimate's model points
        self.rows.append({"poses": poses, "w": w, **errors})

    def mark_vision(self, obs, task: TaskModel) -> None:
        """The step that ends the vision phase, and its last depth image (for the figures)."""
        self.vision["step"] = len(self.rows) - 1
        if obs is not None:
            self.vision.update(depth=np.asarray(obs.depth, np.float32),
                               valid=np.asarray(obs.valid), K=obs.intrinsics.K,
                               X_WC=np.asarray(obs.X_WC))
        self.vision["hole_z"] = task.hole_z

    def arrays(self) -> dict:
        """``particles_<name>`` (steps, K[, 3]) arrays (NaN-padded), ``vision_*``, ``gt``."""
        n_steps, k = len(self.rows), self.k
        out: dict = {"gt": self.true_pose}
        if k > 0 and any(self.rows):
            for name in ("poses", "w", *self.ERRORS):
                shape = (n_steps, k, 3) if name == "poses" else (n_steps, k)
                a = np.full(shape, np.nan)
                for i, row in enumerate(self.rows):
                    if row:
                        v = np.asarray(row[name])
                        a[i, : len(v)] = v
                out["particles_" + name] = a
        for name, v in self.vision.items():
            out["vision_" + name] = np.asarray(v)
        return out


def _write_outputs(result: EpisodeResult, recording, figures: bool, title: str) -> None:
    """``episode.json``, ``summary.json``, ``particles.npz`` and (``figures``) the figures."""
    out = result.out_dir
    _write_json(out / "episode.json", {
        "summary": result.summary, "steps": result.steps,
        "recording": str(recording.path) if recording else None})
    _write_json(out / "summary.json", result.summary)
    np.savez_compressed(out / "particles.npz", **result.particles)
    if figures:
        try:
            from bctoolkit.experiments import plots

            plots.episode_figures(out, result.steps, result.particles, title=title)
        except Exception as e:  # noqa: BLE001 - a figure must not lose the results
            (out / "figures_error.txt").write_text("".join(traceback.format_exception(e)))


def _write_json(path: Path, obj) -> None:
    tmp = path.with_suffix(path.suffix + ".tmp")
    tmp.write_text(json.dumps(to_jsonable(obj), indent=1))
    tmp.replace(path)


# ----------------------------------------------------------------------------- CLI
def _fmt_summary(s: dict) -> str:
    def mm(v):
        return "n/a" if v is None else f"{v * 1e3:.2f} mm"

    def deg(v):
        return "n/a" if v is None else f"{math.degrees(v):.1f}°"

    ins = s.get("inserted")
    to_2mm = s["probes_to_add_s_2mm"]
    return (f"{s['name']}: {s['estimator']}/{s['policy']} on {s['geometry']} (seed {s['seed']})\n"
            f"  ADD-S {mm(s['add_s_m'])} (after vision {mm(s['vision_add_s_m'])}), "
            f"position {mm(s['pos_err_m'])}, "
            f"rotation {deg(s['rot_err_rad'])} (symmetry-aware {deg(s['rot_err_sym_rad'])})\n"
            f"  probes {s['num_probes']} ({s['stop_reason']}), probes to ADD-S <= 2 mm: "
            f"{'never' if to_2mm is None else to_2mm}, "
            f"inserted: {'not tried' if ins is None else ins}, wall {s['wall_s']:.1f} s")


EPISODE_OUTPUTS = ("resolved_config.yaml", "episode.json", "summary.json", "particles.npz",
                   "recording.h5", "convergence.png", "belief_depth.png", "figures_error.txt")


def prepare_out_dir(path, force: bool = False, flag: str = "--out") -> Path:
    """Create the output directory ``path``, refusing one that holds an episode's outputs
    (:data:`EPISODE_OUTPUTS`) unless ``force``, which deletes those outputs first."""
    out = Path(path)
    ensure_writable_dir(out, flag)
    present = [n for n in EPISODE_OUTPUTS if (out / n).exists()]
    if present and not force:
        raise ConfigError(f"{flag} {out}: the directory already holds an episode's outputs "
                          f"({', '.join(present)}); pass --force to overwrite them, or choose "
                          f"another {flag}")
    for n in present:
        (out / n).unlink()
    return out


def ensure_writable_dir(out: Path, flag: str = "--out") -> None:
    """Create directory ``out`` (and its parents) or raise a :class:`ConfigError` saying why
    not: a file in the way, or no permission."""
    for p in (out, *out.parents):
        if p.exists() and not p.is_dir():
            where = "is a file" if p == out else f"is under {p}, which is a file"
            raise ConfigError(f"{flag} {out}: {where}, not a directory; choose a directory path")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise ConfigError(f"{flag} {out}: cannot create the directory ({e.strerror or e}); "
                          f"choose a writable place") from None
    if not os.access(out, os.W_OK | os.X_OK):
        raise ConfigError(f"{flag} {out}: the directory is not writable; choose a writable "
                          f"place")


def _default_out_dir(name: str) -> Path:
    """``runs/<name>-<UTC time>``, with ``-2``, ``-3``, ... when that directory exists."""
    stamp = datetime.now(UTC).strftime("%Y%m%d-%H%M%S")
    out = Path("runs") / f"{name}-{stamp}"
    n = 2
    while out.exists():
        out = Path("runs") / f"{name}-{stamp}-{n}"
        n += 1
    return out


def cli_run(config_path, overrides: list[str], out_dir, force: bool = False,
            observer=None) -> Path:
    """``bctoolkit run CONFIG [--set ...] [--out DIR] [--force]``: one episode, outputs under
    DIR (refused when DIR holds an episode's outputs, unless ``force``); ``observer``: see
    :func:`run_episode`."""
    import typer

    cfg = load_config(EpisodeConfig, config_path, overrides)
    out = prepare_out_dir(_default_out_dir(cfg.name) if out_dir is None else out_dir, force)
    res = run_episode(cfg, out, log=lambda s: typer.echo("  " + s, err=True), observer=observer)
    typer.echo(_fmt_summary(res.summary))
    typer.echo(f"outputs in {out}/ (summary.json, episode.json, resolved_config.yaml, figures)")
    return out
