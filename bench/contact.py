"""Contact forward models and F/T evidence: throughput, evidence time, fidelity vs the world.

Records (bench/results/contact.json, the format of ``bench/_common.py``):
- ``contact_model`` {model, N} hypotheses/s: quasistatic (baseline drake, same run, same
  hypotheses and probe) and drake; ``per_cpu_s`` per CPU-second and ``cpu_ratio`` (the
  ratio in CPU time, less sensitive to the shared machine's load). Quasistatic: median of 5
  after a warm-up; drake: median of 3 (N = 64, 256) or a single timed run (N = 1024, ~20 s)
  after a warm-up.
- ``contact_evidence`` {n_candidates} evidence/s of ``extract_evidence`` on a synthetic probe.
- ``joint_likelihood`` {contact_model: quasistatic, N} evals/s (simulate + contact + trajectory).
- ``contact_localisation`` {world_contact} mm: median distance of the F/T evidence's top point
  to the world's true centre of pressure (from its resultant contact wrench,
  ``adapter.last_probe_truth["contact_cop_W"]``).
- ``contact_fidelity`` {model[, world_contact]}: fraction of Drake iiwa world probes where the
  model, at the world's true hole pose, stops within 0.5 mm of the world's observed stop height
  and its predicted centre of pressure is within 1 mm of the F/T evidence extracted from the
  world's probe (both "no contact" counts as 0 mm; a contact/no-contact mismatch fails).
  ``patch_ok``: the same with "the F/T-localised contact lies within 1 mm of the predicted
  contact patch's convex hull" (what the likelihood's patch mode scores).
- ``contact_fidelity_world_truth`` {model, world_contact}: the acceptance criterion against the
  world's *own* contacts: stop height within 0.5 mm and contact points within 1 mm, the
  symmetric mean Chamfer of the convex hulls of the predicted contact points and of the world's
  contact-surface vertices (``contact_region_W``), each sampled by area
  (:func:`bctoolkit.metrics.contact.hull_chamfer`). The world's contact is its guard's verdict
  (force threshold vs max displacement), as in the observation. Also: ``cop_ok`` (predicted vs
  true centre of pressure within 1 mm), ``patch_ok`` (true centre of pressure within 1 mm of
  the predicted patch hull), the error distributions, per-geometry fractions, the number of
  failing probes (``misses_total``) and the first 25 of them (``misses``).

Probe set: the five table geometries × 4 true hole poses × 8 probes (every 5th aligned with the
pocket, the others ±5 mm, ±0.3 rad off it), pose seed 123: disjoint from the tuning set (pose
seed 7) and the table (pose seed 2026). Both the point-contact and the default hydroelastic
world are run.

Run: ``python bench/contact.py [--quick] [--no-fidelity] [--fidelity-only] [--contacts
hydroelastic] [--world JSON] [--name NAME] [--world-seed S]`` (``--world``: extra world
config keys for the fidelity worlds, e.g. ``'{"descent_free_speed": null}'``; ``--name``: write
bench/results/NAME.json instead of contact.json; ``--world-seed``: another noise replicate of
the same probe set)
(``--no-fidelity`` keeps the committed fidelity records, marked ``carried_over``).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from dataclasses import dataclass, field

os.environ.setdefault("OMP_NUM_THREADS", "1")
sys.path.insert(0, os.path.dirname(__file__))

import numpy as np  # noqa: E402
from _common import Bench, median_time  # noqa: E402

from bctoolkit.core.actions import ProbeAction  # noqa: E402
from bctoolkit.core.config import ScenarioConfig, build  # noqa: E402
from bctoolkit.core.pose import compose, relative  # noqa: E402
from bctoolkit.core.task import TaskModel  # noqa: E402
from bctoolkit.likelihoods.contact import patch_log_likelihood  # noqa: E402
from bctoolkit.likelihoods.contact_evidence import (  # noqa: E402
    extract_evidence,
    synthetic_observation,
)
from bctoolkit.metrics.contact import chamfer_distance, probe_fidelity  # noqa: E402


def hypotheses(task, action, N, rng):
    """Hypotheses around the probe: a mix of rim, top-face, pocket and miss outcomes."""
    p = task.probe_tool_pose(action)
    off = np.c_[rng.uniform(-0.006, 0.006, (N, 2)), rng.uniform(-np.pi, np.pi, N)]
    k = N // 5
    off[:k] = np.c_[rng.uniform(-3e-4, 3e-4, (k, 2)), rng.uniform(-0.01, 0.01, k)]  # aligned
    return compose(p, off)


def throughput(b: Bench, task, Ns, quick: bool):
    rng = np.random.default_rng(0)
    a = ProbeAction(0.002, -0.001, 0.3)
    qs = build("contact_model", {"kind": "quasistatic"}, task)
    dr = build("contact_model", {"kind": "drake"}, task)
    dr.simulate(hypotheses(task, a, 4, rng), a)  # build + warm-up
    for N in Ns:
        H = hypotheses(task, a, N, rng)
        load = os.getloadavg()[0]
        c0 = time.process_time()
        t_q = median_time(lambda H=H: qs.simulate(H, a), repeats=5, warmup=1)
        c_q = (time.process_time() - c0) / 6  # CPU s per call (this process, all threads)
        reps = 1 if (N >= 1024 or quick) else 3
        c0 = time.process_time()
        t_d = median_time(lambda H=H: dr.simulate(H, a), repeats=reps, warmup=0)
        c_d = (time.process_time() - c0) / reps
        v_q, v_d = N / t_q, N / t_d
        extra = {"loadavg_1min": load, "loadavg_1min_after": os.getloadavg()[0]}
        b.record("contact_model", {"model": "drake", "N": N}, v_d, "hypotheses/s",
                 per_cpu_s=N / c_d, **extra)
        b.record("contact_model", {"model": "quasistatic", "N": N}, v_q, "hypotheses/s",
                 baseline="drake", baseline_value=v_d, per_cpu_s=N / c_q,
                 cpu_ratio=c_d / c_q, **extra)
    # F/T evidence step
    x = hypotheses(task, a, 1, np.random.default_rng(3))
    x = compose(x[0], [-0.003, 0.0, 0.0])[None]
    obs = synthetic_observation(task, qs.simulate(x, a), 0, a, rng=np.random.default_rng(1),
                                f_noise=0.05, t_noise=0.002, n_samples=500)
    for n in (1024, 4096):
        from bctoolkit.likelihoods.contact_evidence import EvidenceConfig

        cfg = EvidenceConfig(n_candidates=n)
        t_e = median_time(lambda cfg=cfg: extract_evidence(obs, task, cfg), repeats=9, warmup=1)
        b.record("contact_evidence", {"n_candidates": n, "samples": 500}, 1.0 / t_e, "evidence/s",
                 seconds=t_e)
    J = build("likelihood", {"kind": "joint"}, task)
    H = hypotheses(task, a, 1024, rng)
    t_j = median_time(lambda: J.log_likelihood(H, obs), repeats=5, warmup=1)
    b.record("joint_likelihood", {"contact_model": "quasistatic", "N": 1024}, 1024 / t_j, "evals/s")
    P = H[:128]
    t_p = median_time(lambda: J.pairwise_log_likelihood(P, a), repeats=5, warmup=1)
    b.record("pairwise_log_likelihood", {"contact_model": "quasistatic", "K": 128}, 1.0 / t_p,
             "calls/s", seconds=t_p)


def _dist(x: np.ndarray) -> dict:
    x = np.asarray(x, float)
    x = x[np.isfinite(x) & (x > 0)]
    if not len(x):
        return {"median": None, "p95": None, "max": None}
    return {"median": float(np.median(x) * 1e3), "p95": float(np.quantile(x, 0.95) * 1e3),
            "max": float(x.max() * 1e3)}


#: the worlds' seeds (noise, draws) are WORLD_SEED + pose index (``--world-seed``)
WORLD_SEED = 1000
MAX_MISSES = 25  # failing probes listed per record (misses_total counts them all)
FIDELITY_GEOMETRIES = ("rectangle", "ellipse", "rectangle_teeth", "ellipse_teeth", "arch")
MODELS = ("quasistatic", "drake")


@dataclass
class FidelityTally:
    """What the fidelity probes collect, per contact model."""

    #: vs the F/T-localised evidence: (dz, chamfer, evidence contact, model contact, d_patch)
    evidence: dict = field(default_factory=lambda: {m: [] for m in MODELS})
    #: vs the world's own contacts: (geometry, ProbeFidelity)
    truth: dict = field(default_factory=lambda: {m: [] for m in MODELS})
    #: the first MAX_MISSES failing probes, for diagnosis, and the count of all of them
    misses: dict = field(default_factory=lambda: {m: [] for m in MODELS})
    n_miss: dict = field(default_factory=lambda: {m: 0 for m in MODELS})
    #: F/T localisation error [m] vs the world's true centre of pressure
    localisation: list = field(default_factory=list)


def fidelity(b: Bench, geometries, n_poses: int, n_probes: int, world_contact: str,
             world_set: dict | None = None):
    """Probes on the Drake iiwa world (``n_poses`` true hole poses per geometry, ``n_probes``
    per pose: every 5th aligned with the pocket, the others ±5 mm, ±0.3 rad off it); both
    models simulate each probe at the world's TRUE hole pose. The probe set (seed 123) is fixed
    and shares nothing with the tuning set (pose seed 7) or the table (pose seed 2026)."""
    rng = np.random.default_rng(123)
    tally = FidelityTally()
    for kind in geometries:
        for k in range(n_poses):
            _probe_world(tally, kind, k, n_probes, world_contact, rng, world_set or {})
    _record_evidence_fidelity(b, tally.evidence, world_contact)
    _record_world_truth_fidelity(b, tally, geometries, n_poses, n_probes, world_contact)
    _loc_record(b, tally.localisation, world_contact)


def _probe_world(tally: FidelityTally, kind: str, k: int, n_probes: int, world_contact: str,
                 rng, world_set: dict) -> None:
    """One world (geometry ``kind``, true pose ``k`` drawn from ``rng``; ``world_set``: extra
    world config keys, e.g. the old probe timing) and its probes."""
    physics = {"contact": world_contact, **world_set.get("physics", {})}
    world_cfg = {**world_set, "kind": "drake_iiwa", "physics": physics}
    sc = ScenarioConfig(geometry={"kind": kind}, world=world_cfg)
    task = TaskModel.from_config(sc)
    x_true = task.bounds.sample(1, rng)[0]
    sc = ScenarioConfig(geometry={"kind": kind}, hole_pose=x_true.tolist(), world=world_cfg)
    world = build("adapter", sc.world, sc, task, np.random.default_rng(WORLD_SEED + k))
    x = world.ground_truth()[None]
    models = {m: build("contact_model", {"kind": m}, task) for m in MODELS}
    a_true = relative(task.reference, x[0])
    for j in range(n_probes):
        if j % 5 == 0:
            off = np.array([0.0, 0.0, 0.0])  # aligned: into the pocket
        else:
            off = np.r_[rng.uniform(-0.005, 0.005, 2), rng.uniform(-0.3, 0.3)]
        a = ProbeAction.from_array(compose(a_true, off))
        try:
            obs = world.probe(a)
        except Exception as e:  # a world failure is reported, not counted
            print(f"world probe failed: {e}")
            continue
        ev = extract_evidence(obs, task)
        truth = world.last_probe_truth or {}
        cop = truth.get("contact_cop_W")
        cop_true = cop[0] if cop is not None and len(cop) else None
        if cop_true is not None and ev.in_contact:
            tally.localisation.append(float(np.linalg.norm(ev.points_W[0] - cop_true)))
        for m, model in models.items():
            pred = model.simulate(x, a)
            tally.evidence[m].append(_evidence_row(pred, ev, float(obs.X_WT[-1, 2, 3])))
            _score_world_truth(tally, m, pred, obs, cop_true, truth.get("contact_region_W"),
                               {"geometry": kind, "pose": k, "probe": j}, off, task.hole_z)
    world.close()


def _evidence_row(pred, ev, z_obs: float) -> tuple:
    """(dz, chamfer, evidence contact, model contact, d_patch) of one model's prediction
    against the F/T evidence extracted from the world's probe stopping at z_obs."""
    model_contact = bool(pred.in_contact[0])
    cop_m = pred.points_W[0, :1] if model_contact else np.zeros((0, 3))
    dz = abs(float(pred.stop_z[0]) - z_obs)
    obs_pts = ev.points_W if ev.in_contact else np.zeros((0, 3))
    dc = chamfer_distance(cop_m, obs_pts)
    Q = obs_pts[None] if len(obs_pts) else np.zeros((1, 1, 3))
    # distance of the observed contact to the predicted patch's hull (d² = -ll at σ = 1/√2)
    dp2 = -patch_log_likelihood(pred.points_W, pred.mask, pred.in_contact, Q,
                                np.ones(Q.shape[:2], bool) & bool(len(obs_pts)),
                                np.array([ev.in_contact]), np.sqrt(0.5), 1.0)[0, 0]
    dp = np.sqrt(dp2) if (ev.in_contact == model_contact) else np.inf
    return (dz, dc, bool(ev.in_contact), model_contact, dp)


def _score_world_truth(tally: FidelityTally, m: str, pred, obs, cop_true, region, where: dict,
                       off, hole_z: float) -> None:
    """Score model ``m``'s prediction against the world's own contacts; the world's contact
    is its guard's verdict (force threshold vs max displacement)."""
    z_obs, z_model = float(obs.X_WT[-1, 2, 3]), float(pred.stop_z[0])
    pf = probe_fidelity(z_obs, obs.in_contact, cop_true, z_model, bool(pred.in_contact[0]),
                        pred.points_W[0], pred.mask[0], region)
    tally.truth[m].append((where["geometry"], pf))
    failed = not (pf.ok() and pf.ok(criterion="region"))
    tally.n_miss[m] += failed
    if failed and len(tally.misses[m]) < MAX_MISSES:
        tally.misses[m].append({
            **where, "offset": [round(float(v), 6) for v in off],
            "dz_mm": round(pf.dz * 1e3, 3), "cop_err_mm": round(pf.d_cop * 1e3, 3),
            "patch_dist_mm": round(pf.d_patch * 1e3, 3),
            "region_chamfer_mm": round(pf.d_region * 1e3, 3),
            "world_contact": pf.world_contact, "model_contact": pf.model_contact,
            "z_world_mm": round((z_obs - hole_z) * 1e3, 3),
            "z_model_mm": round((z_model - hole_z) * 1e3, 3)})


def _record_evidence_fidelity(b: Bench, evidence: dict, world_contact: str) -> None:
    """``contact_fidelity`` records: stop height and centre of pressure vs the F/T evidence."""
    for m, r in evidence.items():
        if not r:
            continue
        dz = np.array([v[0] for v in r])
        dc = np.array([v[1] for v in r])
        dp = np.array([v[4] for v in r])
        ok = (dz <= 5e-4) & (dc <= 1e-3)
        params = ({"model": m} if world_contact == "point"
                  else {"model": m, "world_contact": world_contact})
        b.record("contact_fidelity", params, float(ok.mean()), "fraction",
                 probes=len(r), stop_ok=float((dz <= 5e-4).mean()),
                 points_ok=float((dc <= 1e-3).mean()),
                 contact_agree=float(np.mean([v[2] == v[3] for v in r])),
                 stop_err_mm=_dist(dz), chamfer_mm=_dist(dc),
                 patch_ok=float(((dz <= 5e-4) & (dp <= 1e-3)).mean()), patch_dist_mm=_dist(dp),
                 world_contact=world_contact)


WORLD_TRUTH_NOTE = (
    "the issue's criterion against the world's own contacts: stop height within 0.5 mm "
    "of the world's and contact points within 1 mm (symmetric mean Chamfer of the convex "
    "hulls of the predicted contact points and of the world's contact-surface vertices, "
    "each sampled by area); the world's contact is its guard's verdict (a "
    "max-displacement stop is 'no contact', as the observation says); contact / "
    "no-contact must agree, both no-contact passes")
COP_NOTE = ("the same with 'predicted centre of pressure within 1 mm of the world's true one "
            "(from its resultant contact wrench)'")
PATCH_NOTE = ("the same with 'the true centre of pressure lies within 1 mm of the predicted "
              "patch's convex hull' (what the likelihood's default patch mode scores)")


def _record_world_truth_fidelity(b: Bench, tally: FidelityTally, geometries, n_poses: int,
                                 n_probes: int, world_contact: str) -> None:
    """``contact_fidelity_world_truth`` records: the criteria against the world's contacts,
    overall and per geometry, with the failing probes."""
    criteria = ("region", "cop", "patch")
    for m, r in tally.truth.items():
        if not r:
            continue
        pf = [v[1] for v in r]
        per_geom = {}
        for kind in geometries:
            sel = [p for g, p in r if g == kind]
            if sel:
                per_geom[kind] = {"probes": len(sel)} | {
                    f"{c}_ok": float(np.mean([p.ok(criterion=c) for p in sel])) for c in criteria}
        b.record("contact_fidelity_world_truth", {"model": m, "world_contact": world_contact},
                 float(np.mean([p.ok(criterion="region") for p in pf])), "fraction",
                 probes=len(pf), note=WORLD_TRUTH_NOTE,
                 cop_ok=float(np.mean([p.ok(criterion="cop") for p in pf])), cop_note=COP_NOTE,
                 patch_ok=float(np.mean([p.ok(criterion="patch") for p in pf])),
                 patch_note=PATCH_NOTE,
                 stop_ok=float(np.mean([p.dz <= 5e-4 for p in pf])),
                 contact_agree=float(np.mean([p.world_contact == p.model_contact for p in pf])),
                 stop_err_mm=_dist([p.dz for p in pf]),
                 region_chamfer_mm=_dist([p.d_region for p in pf]),
                 cop_err_mm=_dist([p.d_cop for p in pf]),
                 patch_dist_mm=_dist([p.d_patch for p in pf]),
                 per_geometry=per_geom, misses_total=tally.n_miss[m], misses=tally.misses[m],
                 geometries=list(geometries), poses_per_geometry=n_poses,
                 probes_per_pose=n_probes)


def _loc_record(b: Bench, loc: list, world_contact: str):
    if loc:
        e = np.asarray(loc)
        b.record("contact_localisation", {"world_contact": world_contact},
                 float(np.median(e) * 1e3), "mm", p95_mm=float(np.quantile(e, 0.95) * 1e3),
                 within_1mm=float(np.mean(e <= 1e-3)), probes=len(e))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--no-fidelity", action="store_true")
    ap.add_argument("--fidelity-only", action="store_true")
    ap.add_argument("--contacts", default="point,hydroelastic",
                    help="comma-separated world contact models for the fidelity records")
    ap.add_argument("--world", default="{}",
                    help="JSON of extra world config keys, e.g. '{\"descent_free_speed\": null}'")
    ap.add_argument("--name", default="contact", help="results file bench/results/NAME.json")
    ap.add_argument("--world-seed", type=int, default=WORLD_SEED,
                    help="the worlds' seed base (the probe set stays): noise replicates")
    args = ap.parse_args()
    globals()["WORLD_SEED"] = args.world_seed
    world_set = json.loads(args.world)
    b = Bench(args.name)
    t0 = time.perf_counter()
    if not args.fidelity_only:
        task = TaskModel.from_config(ScenarioConfig())  # rectangle_teeth, default probe settings
        throughput(b, task, (64, 256) if args.quick else (64, 256, 1024), args.quick)
    if not args.no_fidelity:
        geoms, n_poses, n_probes = ((("rectangle_teeth",), 1, 5) if args.quick
                                    else (FIDELITY_GEOMETRIES, 4, 8))
        for wc in args.contacts.split(","):
            try:
                fidelity(b, geoms, n_poses, n_probes, wc, world_set)
            except ImportError as e:
                print(f"fidelity skipped: the world is not available ({e})")
    if args.no_fidelity:
        carry_over(b)
    b.write()
    print(f"total {time.perf_counter() - t0:.1f} s")


def carry_over(b: Bench) -> None:
    """Keep the committed file's records that this run did not produce (the fidelity ones
    under ``--no-fidelity``), marked ``carried_over: true``."""
    from _common import RESULTS

    path = RESULTS / "contact.json"
    if not path.exists():
        return
    done = {r["name"] for r in b.records}
    for r in json.loads(path.read_text())["records"]:
        if r["name"] not in done:
            b.records.append({**r, "carried_over": True})


if __name__ == "__main__":
    main()
