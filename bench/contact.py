"""Contact forward models and F/T evidence: throughput, evidence time, fidelity vs the world.

Records (bench/results/contact.json, DESIGN.md format):
- ``contact_model`` {model, N} hypotheses/s: quasistatic (baseline drake, same run, same
  hypotheses and probe) and drake. Quasistatic: median of 5 after a warm-up; drake: median of
  3 (N = 64, 256) or a single timed run (N = 1024, ~20 s) after a warm-up.
- ``contact_evidence`` {n_candidates} evidence/s of ``extract_evidence`` on a synthetic probe.
- ``joint_likelihood`` {contact_model: quasistatic, N} evals/s (simulate + contact + trajectory).
- ``contact_localisation`` {world_contact} mm: median distance of the F/T evidence's top point
  to the world's true contact centre (force-weighted mean of its contact points /
  hydroelastic surface centroids at the stop; ``adapter.last_probe_truth``).
- ``contact_fidelity`` {model[, world_contact]}: fraction of Drake iiwa world probes where the
  model, at the world's true hole pose, stops within 0.5 mm of the world's observed stop height
  and its contact points are within 1 mm (symmetric mean Chamfer) of the F/T evidence extracted
  from the world's probe (both "no contact" counts as 0 mm; a contact/no-contact mismatch
  fails). Extra fields give the error distributions. The point-contact world and the default
  hydroelastic world (``physics.contact``) are both reported. ``patch_ok``: the same with the contact
  criterion "the F/T-localised contact lies within 1 mm of the predicted contact patch's
  convex hull" (what the likelihood's patch mode scores); ``chamfer_mm`` / ``patch_dist_mm``
  give the distributions.
- ``contact_fidelity_world_truth`` {model, world_contact}: the issue's criterion against the
  world's *own* contacts rather than the noisy F/T evidence: stop height within 0.5 mm of the
  world's and the predicted centre of pressure within 1 mm of the world's true contact-force
  centre (contact / no-contact must agree; both no-contact passes).

Run: ``python bench/contact.py [--quick] [--no-fidelity] [--fidelity-only]``.
"""

from __future__ import annotations

import argparse
import os
import sys
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")
sys.path.insert(0, os.path.dirname(__file__))

import numpy as np  # noqa: E402
from _common import Bench, median_time  # noqa: E402

from bctoolkit.core.actions import ProbeAction  # noqa: E402
from bctoolkit.core.config import ScenarioConfig, build  # noqa: E402
from bctoolkit.core.pose import compose, relative  # noqa: E402
from bctoolkit.core.task import TaskModel  # noqa: E402
from bctoolkit.likelihoods.contact import patch_log_likelihood  # noqa: E402
from bctoolkit.likelihoods.contact_evidence import extract_evidence, synthetic_observation  # noqa: E402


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
        t_q = median_time(lambda H=H: qs.simulate(H, a), repeats=5, warmup=1)
        reps = 1 if (N >= 1024 or quick) else 3
        t_d = median_time(lambda H=H: dr.simulate(H, a), repeats=reps, warmup=0)
        v_q, v_d = N / t_q, N / t_d
        b.record("contact_model", {"model": "drake", "N": N}, v_d, "hypotheses/s")
        b.record("contact_model", {"model": "quasistatic", "N": N}, v_q, "hypotheses/s",
                 baseline="drake", baseline_value=v_d)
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
    b.record("pairwise_log_likelihood", {"contact_model": "quasistatic", "K": 128}, 1.0 / t_p, "calls/s",
             seconds=t_p)


def chamfer(P, Q) -> float:
    """Symmetric mean Chamfer distance [m] of two point sets (0 if both are empty)."""
    if len(P) == 0 and len(Q) == 0:
        return 0.0
    if len(P) == 0 or len(Q) == 0:
        return np.inf
    d = np.linalg.norm(P[:, None] - Q[None], axis=-1)
    return 0.5 * (d.min(1).mean() + d.min(0).mean())


def fidelity(b: Bench, n_poses: int, n_probes: int, world_contact: str):
    rng = np.random.default_rng(123)
    rows = {"quasistatic": [], "drake": []}
    vs_true = {"quasistatic": [], "drake": []}  # (model CoP vs true CoP, true CoP vs patch hull)
    # against the world's own contacts (not the F/T-localised evidence): (dz, d_cop or 0/inf)
    rows_true = {"quasistatic": [], "drake": []}
    loc = []  # F/T localisation error vs the world's true centre of pressure
    for k in range(n_poses):
        sc = ScenarioConfig(world={"kind": "drake_iiwa", "physics": {"contact": world_contact}})
        task = TaskModel.from_config(sc)
        x_true = task.bounds.sample(1, rng)[0]
        sc = ScenarioConfig(hole_pose=x_true.tolist(),
                            world={"kind": "drake_iiwa", "physics": {"contact": world_contact}})
        world = build("adapter", sc.world, sc, task, np.random.default_rng(1000 + k))
        x = world.ground_truth()[None]
        models = {m: build("contact_model", {"kind": m}, task) for m in rows}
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
            z_obs = float(obs.X_WT[-1, 2, 3])
            truth = getattr(world, "last_probe_truth", None) or {}
            tp, tf = truth.get("contact_points_W"), truth.get("contact_forces_W")
            cop_true = None
            if tp is not None and len(tp) and ev.in_contact:
                wts = np.linalg.norm(tf, axis=1) + 1e-12
                cop_true = (tp * wts[:, None]).sum(0) / wts.sum()
                loc.append(float(np.linalg.norm(ev.points_W[0] - cop_true)))
            true_contact = tp is not None and len(tp) > 0
            for m, model in models.items():
                pred = model.simulate(x, a)
                cop = pred.points_W[0, :1] if pred.in_contact[0] else np.zeros((0, 3))
                dz = abs(float(pred.stop_z[0]) - z_obs)
                obs_pts = ev.points_W if ev.in_contact else np.zeros((0, 3))
                dc = chamfer(cop, obs_pts)
                Q = obs_pts[None] if len(obs_pts) else np.zeros((1, 1, 3))
                # distance of the observed contact to the predicted patch's hull (d² = -ll at σ = 1/√2)
                dp2 = -patch_log_likelihood(pred.points_W, pred.mask, pred.in_contact, Q,
                                            np.ones(Q.shape[:2], bool) & bool(len(obs_pts)),
                                            np.array([ev.in_contact]), np.sqrt(0.5), 1.0)[0, 0]
                dp = np.sqrt(dp2) if (ev.in_contact == bool(pred.in_contact[0])) else np.inf
                rows[m].append((dz, dc, bool(ev.in_contact), bool(pred.in_contact[0]), dp))
                if tp is not None:
                    if bool(pred.in_contact[0]) != true_contact:
                        d_w = np.inf
                    elif true_contact:
                        wts = np.linalg.norm(tf, axis=1) + 1e-12
                        d_w = float(np.linalg.norm(cop[0] - (tp * wts[:, None]).sum(0) / wts.sum()))
                    else:
                        d_w = 0.0
                    rows_true[m].append((dz, d_w))
                if cop_true is not None and pred.in_contact[0]:
                    d_true = -patch_log_likelihood(pred.points_W, pred.mask, pred.in_contact,
                                                   cop_true[None, None], np.ones((1, 1), bool),
                                                   np.array([True]), np.sqrt(0.5), 1.0)[0, 0]
                    vs_true[m].append((float(np.linalg.norm(cop[0] - cop_true)), float(np.sqrt(d_true))))
        world.close()
    for m, r in rows.items():
        if not r:
            continue
        dz = np.array([v[0] for v in r])
        dc = np.array([v[1] for v in r])
        dp = np.array([v[4] for v in r])
        ok = (dz <= 5e-4) & (dc <= 1e-3)
        ok_patch = (dz <= 5e-4) & (dp <= 1e-3)
        fin = dc[np.isfinite(dc)]
        finp = dp[np.isfinite(dp)]
        params = {"model": m} if world_contact == "point" else {"model": m, "world_contact": world_contact}
        b.record("contact_fidelity", params, float(ok.mean()), "fraction",
                 probes=len(r), stop_ok=float((dz <= 5e-4).mean()), points_ok=float((dc <= 1e-3).mean()),
                 contact_agree=float(np.mean([v[2] == v[3] for v in r])),
                 stop_err_mm={"median": float(np.median(dz) * 1e3), "p95": float(np.quantile(dz, 0.95) * 1e3),
                              "max": float(dz.max() * 1e3)},
                 chamfer_mm={"median": float(np.median(fin) * 1e3) if len(fin) else None,
                             "p95": float(np.quantile(fin, 0.95) * 1e3) if len(fin) else None,
                             "max": float(fin.max() * 1e3) if len(fin) else None},
                 patch_ok=float(ok_patch.mean()),
                 vs_world_truth=None if not vs_true[m] else {
                     "cop_err_mm_median": float(np.median([v[0] for v in vs_true[m]]) * 1e3),
                     "true_cop_to_patch_mm_p95": float(np.quantile([v[1] for v in vs_true[m]], 0.95) * 1e3),
                     "n": len(vs_true[m])},
                 patch_dist_mm={"median": float(np.median(finp) * 1e3) if len(finp) else None,
                                "p95": float(np.quantile(finp, 0.95) * 1e3) if len(finp) else None,
                                "max": float(finp.max() * 1e3) if len(finp) else None},
                 world_contact=world_contact)
    for m, r in rows_true.items():
        if not r:
            continue
        dz = np.array([v[0] for v in r])
        dw = np.array([v[1] for v in r])
        fin = dw[np.isfinite(dw) & (dw > 0)]
        b.record("contact_fidelity_world_truth", {"model": m, "world_contact": world_contact},
                 float(((dz <= 5e-4) & (dw <= 1e-3)).mean()), "fraction", probes=len(r),
                 note="stop height within 0.5 mm of the world's and predicted centre of pressure within "
                      "1 mm of the world's true contact-force centre (contact/no-contact must agree)",
                 cop_err_mm={"median": float(np.median(fin) * 1e3) if len(fin) else None,
                             "p95": float(np.quantile(fin, 0.95) * 1e3) if len(fin) else None,
                             "max": float(fin.max() * 1e3) if len(fin) else None})
    _loc_record(b, loc, world_contact)


def _loc_record(b: Bench, loc: list, world_contact: str):
    if loc:
        e = np.asarray(loc)
        b.record("contact_localisation", {"world_contact": world_contact}, float(np.median(e) * 1e3), "mm",
                 p95_mm=float(np.quantile(e, 0.95) * 1e3), within_1mm=float(np.mean(e <= 1e-3)), probes=len(e))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--no-fidelity", action="store_true")
    ap.add_argument("--fidelity-only", action="store_true")
    args = ap.parse_args()
    b = Bench("contact")
    t0 = time.perf_counter()
    if not args.fidelity_only:
        task = TaskModel.from_config(ScenarioConfig())  # rectangle_teeth, default probe settings
        throughput(b, task, (64, 256) if args.quick else (64, 256, 1024), args.quick)
    if not args.no_fidelity:
        n_poses, n_probes = (1, 5) if args.quick else (3, 12)
        for wc in ("point", "hydroelastic"):
            try:
                fidelity(b, n_poses, n_probes, wc)
            except ImportError as e:
                print(f"fidelity skipped: the world is not available ({e})")
    b.write()
    print(f"total {time.perf_counter() - t0:.1f} s")


if __name__ == "__main__":
    main()
