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
5. insertion at ``estimator.estimate()``.

After every measurement the estimate is scored (ADD-S, ADD, position error, geodesic and
symmetry-aware rotation error) and the belief summarised (ESS, spreads, entropy).

Outputs (``out_dir``): ``resolved_config.yaml``, ``episode.json`` (the steps), ``summary.json``,
``particles.npz`` (top-K particles per step with their errors, the last vision depth image,
for the report's figures), the HDF5 recording when the world supports it, and figures.
"""

from __future__ import annotations

import json
import math
import time
import traceback
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path

import numpy as np

from bctoolkit.core.belief import GaussianBelief, ParticleBelief
from bctoolkit.core.config import EpisodeConfig, build, load_config, write_resolved
from bctoolkit.core.errors import BctoolkitError
from bctoolkit.core.task import TaskModel
from bctoolkit.experiments.store import to_jsonable

__all__ = ["EpisodeResult", "run_episode", "cli_run", "seed_streams", "ADD_S_THRESHOLD_M",
           "SUMMARY_KEYS"]

ADD_S_THRESHOLD_M = 0.002  # "probes to ADD-S <= 2 mm" (paper Fig. 6)
MODEL_POINTS = 1024  # model points for ADD/ADD-S (closed under the symmetry group)
SUMMARY_KEYS = ("add_s_m", "pos_err_m", "rot_err_rad", "rot_err_sym_rad", "inserted",
                "num_probes", "probes_to_add_s_2mm", "wall_s", "estimator", "policy",
                "geometry", "seed")


def seed_streams(seed: int) -> dict[str, np.random.Generator]:
    """Independent generators for the world, the estimator and the policy."""
    ss = np.random.SeedSequence(int(seed))
    w, e, p, m = ss.spawn(4)
    return {"world": np.random.default_rng(w), "estimator": np.random.default_rng(e),
            "policy": np.random.default_rng(p), "metrics": np.random.default_rng(m)}


@dataclass
class EpisodeResult:
    summary: dict
    steps: list[dict]
    out_dir: Path | None = None
    particles: dict = field(default_factory=dict, repr=False)


# ----------------------------------------------------------------------------- scoring
class Scorer:
    """Pose errors of estimates against the ground truth, symmetry-aware where asked."""

    def __init__(self, geometry, hole_z: float, rng: np.random.Generator, n_points: int = MODEL_POINTS):
        import importlib

        # the module (bctoolkit.metrics re-exports a function of the same name)
        self.pe = importlib.import_module("bctoolkit.metrics.pose_errors")
        self.geometry = geometry
        self.hole_z = float(hole_z)
        self.symmetry = np.asarray(getattr(geometry, "symmetry", [0.0]), dtype=np.float64).reshape(-1)
        if self.symmetry.size == 0:
            self.symmetry = np.zeros(1)
        # The model M, closed under the object's symmetry group: a pose that differs from the
        # truth by a symmetry maps M exactly onto itself, so its ADD-S is 0 and not the
        # nearest-neighbour spacing of a random sample (mm for a few hundred points).
        S = len(self.symmetry)
        base = np.asarray(geometry.model_points(max(1, n_points // S), rng), dtype=np.float64)
        self.points = self._close(base)
        self.points_coarse = self._close(base[::4])  # a cheaper subset, on request

    def _close(self, P: np.ndarray) -> np.ndarray:
        c, s = np.cos(self.symmetry), np.sin(self.symmetry)
        R = np.zeros((len(self.symmetry), 3, 3))
        R[:, 0, 0], R[:, 0, 1], R[:, 1, 0], R[:, 1, 1], R[:, 2, 2] = c, -s, s, c, 1.0
        return np.einsum("sij,mj->smi", R, P).reshape(-1, 3)

    def errors(self, est, gt, coarse: bool = False) -> dict[str, np.ndarray]:
        """est (K, 3) or (3,), gt (3,) planar poses -> dict of (K,) arrays [m, rad];
        ``coarse`` uses a quarter of the model points (cheaper, with a higher sampling floor)."""
        P = self.points_coarse if coarse else self.points
        pe = self.pe
        est = np.atleast_2d(np.asarray(est, dtype=np.float64))
        G = np.asarray(gt, dtype=np.float64).reshape(1, 3)

        def arr(v):
            return np.asarray(v, dtype=np.float64).reshape(-1)

        return {
            "add_s_m": arr(pe.add_s(est, G, P)),
            "add_m": arr(pe.add(est, G, P)),
            "pos_err_m": arr(pe.translation_error(est, G)),
            "rot_err_rad": arr(pe.rotation_error(est, G)),
            "rot_err_sym_rad": arr(pe.symmetric_rotation_error(est, G, self.symmetry)),
        }

    def one(self, est, gt) -> dict[str, float]:
        return {k: float(v[0]) for k, v in self.errors(est, gt).items()}


def belief_stats(belief, symmetry_order: int) -> dict:
    """JSON-able summary of a belief: type, size, ESS, spreads, entropy."""
    d: dict = {"type": type(belief).__name__}
    try:
        if isinstance(belief, ParticleBelief):
            d.update(n=len(belief), ess=belief.ess, entropy=belief.entropy(),
                     position_spread_m=belief.position_spread(),
                     yaw_spread_rad=belief.yaw_spread(symmetry_order))
        elif isinstance(belief, GaussianBelief):
            d.update(entropy=belief.entropy(), position_spread_m=belief.position_spread(),
                     yaw_spread_rad=belief.yaw_spread(), std=np.sqrt(np.clip(np.diag(belief.cov), 0, None)))
        else:
            for name in ("position_spread", "yaw_spread", "entropy"):
                fn = getattr(belief, name, None)
                if callable(fn):
                    d[name] = fn()
    except Exception as e:  # noqa: BLE001 - statistics must not kill an episode
        d["error"] = repr(e)
    return to_jsonable(d)


# ----------------------------------------------------------------------------- plugin glue
def _candidates(policy, belief, task: TaskModel, rng):
    """The policy's finite candidate set A_dip (policies package's generator)."""
    own = getattr(policy, "candidates", None)
    if callable(own):
        return list(own(belief))
    from bctoolkit.policies.base import candidate_actions

    return list(candidate_actions(belief, task))


def _should_stop(policy, estimator, belief) -> bool:
    """The stopping criterion besides the budget (belief concentrated), if the policy has one."""
    for obj in (policy, estimator):
        fn = getattr(obj, "should_stop", None)
        if callable(fn):
            return bool(fn(belief))
    return False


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
    if getattr(cfg.scenario.world, "record", None):
        return adapter, None
    try:
        from bctoolkit.sim.replay import Recorder
    except ImportError:
        return adapter, None
    rec = _Recording(adapter, Recorder(path, cfg.scenario, adapter.ground_truth()))
    return rec, rec


# ----------------------------------------------------------------------------- the episode
def run_episode(cfg: EpisodeConfig, out_dir: str | Path | None = None, *, record: bool = True,
                figures: bool = True, particles_k: int = 64, log=None) -> EpisodeResult:
    """Run one episode; write its outputs under ``out_dir`` (if given) and return them.

    ``particles_k``: how many of the highest-weight particles are kept per step for figures.
    ``log``: optional callable(str) for progress lines.
    """
    t_start = time.perf_counter()
    out = Path(out_dir) if out_dir is not None else None
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
        write_resolved(cfg, out)
    say = log or (lambda s: None)
    rngs = seed_streams(cfg.seed)
    timings: dict[str, float] = {}

    def tic(name, t0):
        timings[name] = timings.get(name, 0.0) + (time.perf_counter() - t0)

    t0 = time.perf_counter()
    task = TaskModel.from_config(cfg.scenario)
    # estimator and policy first: one that refuses to run here fails before the world is built
    estimator = build("estimator", cfg.estimator, task)
    policy = build("policy", cfg.policy, task)
    policy.bind(estimator)
    adapter = build("adapter", cfg.scenario.world, cfg.scenario, task, rngs["world"])
    recorder = None
    try:
        if record and out is not None:
            adapter, recorder = _open_recorder(adapter, out / "recording.h5", cfg)
        gt = np.asarray(adapter.ground_truth(), dtype=np.float64).reshape(3)
        scorer = Scorer(task.geometry, task.hole_z, rngs["metrics"])
        sym_order = max(1, len(scorer.symmetry))
        tic("build_s", t0)

        steps: list[dict] = []
        part = _ParticleLog(particles_k, scorer, gt)

        def score(phase: str, **extra):
            t1 = time.perf_counter()
            belief = estimator.belief()
            est = np.asarray(estimator.estimate(), dtype=np.float64).reshape(3)
            step = {"index": len(steps), "phase": phase}
            step.update(scorer.one(est, gt))
            step["estimate"] = est
            step["belief"] = belief_stats(belief, sym_order)
            step.update(extra)
            steps.append(to_jsonable(step))
            part.add(belief)
            tic("metrics_s", t1)
            return belief

        t0 = time.perf_counter()
        estimator.reset(task.bounds, rngs["estimator"])
        tic("reset_s", t0)
        belief = score("prior")

        # vision phase
        last_depth = None
        for k in range(cfg.vision.frames):
            t0 = time.perf_counter()
            obs = adapter.observe_depth()
            t_obs = time.perf_counter() - t0
            t0 = time.perf_counter()
            diag = estimator.update(obs)
            t_upd = time.perf_counter() - t0
            timings["vision_obs_s"] = timings.get("vision_obs_s", 0.0) + t_obs
            timings["vision_update_s"] = timings.get("vision_update_s", 0.0) + t_upd
            last_depth = obs
            belief = score("vision", frame=k + 1, obs_s=t_obs, update_s=t_upd, diag=_diag(diag))
            say(f"vision {k + 1}/{cfg.vision.frames}: ADD-S {steps[-1]['add_s_m'] * 1e3:.2f} mm")
        part.mark_vision(last_depth, task)

        # contact phase
        stop_reason = "budget"
        num_probes = 0
        if not getattr(estimator, "uses_contact", True):
            stop_reason = "vision_only_estimator"
        elif cfg.budget.probes == 0:
            stop_reason = "no_probe_budget"
        else:
            for j in range(cfg.budget.probes):
                if _should_stop(policy, estimator, belief):
                    stop_reason = "belief_concentrated"
                    break
                t0 = time.perf_counter()
                cands = _candidates(policy, belief, task, rngs["policy"])
                a = policy.select(belief, cands, rngs["policy"])
                t_sel = time.perf_counter() - t0
                t0 = time.perf_counter()
                obs = adapter.probe(a)
                t_obs = time.perf_counter() - t0
                t0 = time.perf_counter()
                diag = estimator.update(obs, a)
                t_upd = time.perf_counter() - t0
                for name, dt in (("select_s", t_sel), ("probe_s", t_obs), ("contact_update_s", t_upd)):
                    timings[name] = timings.get(name, 0.0) + dt
                num_probes += 1
                belief = score("contact", probe=j + 1, action=a.as_array(),
                               in_contact=bool(getattr(obs, "in_contact", False)),
                               stop_reason=getattr(getattr(obs, "stop_reason", None), "value", None),
                               num_candidates=len(cands), select_s=t_sel, obs_s=t_obs,
                               update_s=t_upd, diag=_diag(diag))
                say(f"probe {j + 1}/{cfg.budget.probes}: ADD-S {steps[-1]['add_s_m'] * 1e3:.2f} mm")

        # insertion
        estimate = np.asarray(estimator.estimate(), dtype=np.float64).reshape(3)
        insertion = None
        if cfg.insert:
            t0 = time.perf_counter()
            res = adapter.insert(estimate)
            tic("insert_s", t0)
            insertion = res.to_dict() if hasattr(res, "to_dict") else dict(res)
    finally:
        try:
            adapter.close()
        except Exception:  # noqa: BLE001 - closing must not mask the episode's own error
            pass
    wall = time.perf_counter() - t_start

    final = steps[-1]
    vision_last = [s for s in steps if s["phase"] in ("prior", "vision")][-1]
    summary = {
        "name": cfg.name,
        "estimator": cfg.estimator.kind,
        "policy": cfg.policy.kind,
        "geometry": cfg.scenario.geometry.kind,
        "seed": cfg.seed,
        "hole_pose": gt,
        "estimate": estimate,
        "add_s_m": final["add_s_m"],
        "add_m": final["add_m"],
        "pos_err_m": final["pos_err_m"],
        "rot_err_rad": final["rot_err_rad"],
        "rot_err_sym_rad": final["rot_err_sym_rad"],
        "vision_add_s_m": vision_last["add_s_m"],
        "inserted": None if insertion is None else bool(insertion.get("success")),
        "insertion": insertion,
        "num_probes": num_probes,
        "vision_frames": cfg.vision.frames,
        "stop_reason": stop_reason,
        "probes_to_add_s_2mm": _probes_to(steps, "add_s_m", ADD_S_THRESHOLD_M),
        "probes_to_add_2mm": _probes_to(steps, "add_m", ADD_S_THRESHOLD_M),
        "belief": final["belief"],
        "timings": timings,
        "wall_s": wall,
    }
    summary = to_jsonable(summary)
    result = EpisodeResult(summary, steps, out, part.arrays())
    if out is not None:
        _write_json(out / "episode.json", {"summary": summary, "steps": steps,
                                           "recording": str(recorder_path(recorder)) if recorder else None})
        _write_json(out / "summary.json", summary)
        part.save(out / "particles.npz")
        if figures:
            try:
                from bctoolkit.experiments import report

                report.episode_figures(out, steps, result.particles, title=f"{cfg.name}: {summary['geometry']}")
            except Exception as e:  # noqa: BLE001 - a figure must not lose the results
                (out / "figures_error.txt").write_text("".join(traceback.format_exception(e)))
    return result


def recorder_path(recorder):
    return getattr(recorder, "path", None)


def _diag(d) -> dict:
    if not isinstance(d, dict):
        return {}
    return to_jsonable({k: v for k, v in d.items() if not isinstance(v, np.ndarray) or v.size <= 16})


def _probes_to(steps: list[dict], key: str, thr: float):
    """Contact probes taken when ``key`` first falls to ``thr`` or below (0: after vision);
    None if it never does."""
    for s in steps:
        if s["phase"] == "prior":
            continue
        v = s.get(key)
        if v is not None and v <= thr:
            return int(s.get("probe", 0)) if s["phase"] == "contact" else 0
    return None


def _write_json(path: Path, obj) -> None:
    tmp = path.with_suffix(path.suffix + ".tmp")
    tmp.write_text(json.dumps(to_jsonable(obj), indent=1))
    tmp.replace(path)


class _ParticleLog:
    """Top-K particles per step with their errors, for the convergence and belief figures."""

    def __init__(self, k: int, scorer: Scorer, gt: np.ndarray):
        self.k, self.scorer, self.gt = int(k), scorer, gt
        self.rows: list[dict] = []
        self.vision: dict = {}

    def add(self, belief) -> None:
        if self.k <= 0 or not isinstance(belief, ParticleBelief):
            self.rows.append({})
            return
        top = belief.top_k(self.k)
        # weights of the kept particles within the full belief
        W = np.exp(top.log_w - np.max(belief.log_w)) / np.sum(np.exp(belief.log_w - np.max(belief.log_w)))
        e = self.scorer.errors(top.poses, self.gt)  # same model points as the estimate's
        self.rows.append({"poses": top.poses, "w": W, **e})

    def mark_vision(self, obs, task: TaskModel) -> None:
        self.vision["step"] = len(self.rows) - 1
        if obs is not None:
            self.vision.update(depth=np.asarray(obs.depth, np.float32), valid=np.asarray(obs.valid),
                               K=obs.intrinsics.K, X_WC=np.asarray(obs.X_WC))
        self.vision["hole_z"] = task.hole_z

    def arrays(self) -> dict:
        S, K = len(self.rows), self.k
        out: dict = {"gt": self.gt}
        if K > 0 and any(self.rows):
            for name in ("poses", "w", "add_s_m", "add_m", "pos_err_m", "rot_err_rad", "rot_err_sym_rad"):
                shape = (S, K, 3) if name == "poses" else (S, K)
                a = np.full(shape, np.nan)
                for i, r in enumerate(self.rows):
                    if r:
                        v = np.asarray(r[name])
                        a[i, : len(v)] = v
                out["particles_" + name] = a
        for k, v in self.vision.items():
            out["vision_" + k] = np.asarray(v)
        return out

    def save(self, path: Path) -> None:
        np.savez_compressed(path, **self.arrays())


# ----------------------------------------------------------------------------- CLI
def _fmt_summary(s: dict) -> str:
    mm = lambda v: "n/a" if v is None else f"{v * 1e3:.2f} mm"  # noqa: E731
    deg = lambda v: "n/a" if v is None else f"{math.degrees(v):.1f}°"  # noqa: E731
    ins = s.get("inserted")
    return (f"{s['name']}: {s['estimator']}/{s['policy']} on {s['geometry']} (seed {s['seed']})\n"
            f"  ADD-S {mm(s['add_s_m'])} (after vision {mm(s['vision_add_s_m'])}), position {mm(s['pos_err_m'])}, "
            f"rotation {deg(s['rot_err_rad'])} (symmetry-aware {deg(s['rot_err_sym_rad'])})\n"
            f"  probes {s['num_probes']} ({s['stop_reason']}), probes to ADD-S <= 2 mm: "
            f"{'never' if s['probes_to_add_s_2mm'] is None else s['probes_to_add_s_2mm']}, "
            f"inserted: {'not tried' if ins is None else ins}, wall {s['wall_s']:.1f} s")


def cli_run(config_path, overrides: list[str], out_dir) -> Path:
    """``bctoolkit run CONFIG [--set ...] [--out DIR]``: one episode, outputs under DIR."""
    import typer

    cfg = load_config(EpisodeConfig, config_path, overrides)
    if out_dir is None:
        stamp = datetime.now(UTC).strftime("%Y%m%d-%H%M%S")
        out_dir = Path("runs") / f"{cfg.name}-{stamp}"
    out = Path(out_dir)
    try:
        res = run_episode(cfg, out, log=lambda s: typer.echo("  " + s, err=True))
    except BctoolkitError:
        raise
    typer.echo(_fmt_summary(res.summary))
    typer.echo(f"outputs in {out}/ (summary.json, episode.json, resolved_config.yaml, figures)")
    return out
