"""Update cost of the baseline estimators vs the SMC on the same depth frame and contact set.

Writes bench/results/baselines.json: ``estimator_update`` records, params
``{"estimator", "observation": "depth"|"contact", ...}``, unit s (median wall time of one
``update``), baseline ``smc`` on the same observation (ratio = value / smc).

The frame is an open3d ray-cast of the nominal rectangle_teeth block at a fixed pose (plus
0.5 mm Gaussian depth noise); the contact set is three guarded probes simulated at that pose
by the quasi-static contact model and turned into raw F/T observations
(``contact_evidence.synthetic_observation``), so every estimator runs its own evidence
extraction. A depth update is timed from ``reset`` (the state the vision phase starts from);
a contact update is timed after a fresh reset + vision update, one probe at a time. Rounds
interleave the estimators.

Usage: OMP_NUM_THREADS=1 python bench/baselines.py [--repeats 5] [--quick]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import Bench  # noqa: E402

ESTIMATORS = [
    ("smc", {"kind": "smc"}),
    ("pf", {"kind": "pf"}),
    ("manifold_ukf", {"kind": "manifold_ukf"}),
    ("manifold_ukf[sdf]", {"kind": "manifold_ukf", "vision": "sdf"}),
    ("gtsam", {"kind": "gtsam", "solver": "lm"}),
    ("gtsam[isam2]", {"kind": "gtsam", "solver": "isam2"}),
    ("planar_icp", {"kind": "planar_icp"}),
    ("ransac_icp", {"kind": "ransac_icp"}),
    ("kiss_icp", {"kind": "kiss_icp"}),
]


def scene(seed: int = 0):
    from bctoolkit.core.actions import ProbeAction
    from bctoolkit.core.config import ScenarioConfig, build
    from bctoolkit.core.observations import DepthObservation
    from bctoolkit.core.task import TaskModel
    from bctoolkit.estimators.registration import raycast_depth
    from bctoolkit.likelihoods.contact_evidence import synthetic_observation

    rng = np.random.default_rng(seed)
    task = TaskModel.from_config(ScenarioConfig())
    true = task.bounds.center + np.array([0.004, -0.003, 0.7])
    d = raycast_depth(task, true)
    noisy = np.where(d.valid, d.depth + rng.normal(0, 5e-4, d.depth.shape), 0.0)
    frame = DepthObservation(noisy, d.intrinsics, d.X_WC, d.valid)
    cm = build("contact_model", {"kind": "quasistatic"}, task)
    probes = []
    for a in [ProbeAction(0.006, 0.0), ProbeAction(-0.004, -0.003, 0.5), ProbeAction(0.02, 0.02)]:
        pred = cm.simulate(true[None], a)
        probes.append(synthetic_observation(task, pred, 0, a, rng=rng, f_noise=0.05, t_noise=0.002))
    return task, frame, probes


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--quick", action="store_true", help="1 repeat, smaller SMC (smoke test)")
    args = ap.parse_args(argv)
    from bctoolkit.core.config import build

    repeats = 1 if args.quick else args.repeats
    task, frame, probes = scene()
    ests = []
    for name, cfg in ESTIMATORS:
        cfg = dict(cfg)
        if args.quick and cfg["kind"] in ("smc", "pf"):
            cfg["num_particles"] = 200
        ests.append((name, cfg, build("estimator", cfg, task)))

    t_depth = {n: [] for n, _, _ in ests}
    t_contact = {n: [] for n, _, e in ests if e.uses_contact}
    for r in range(repeats + 1):  # round 0 is the warm-up
        for name, _, est in ests:
            est.reset(task.bounds, np.random.default_rng(r))
            t0 = time.perf_counter()
            est.update(frame)
            dt = time.perf_counter() - t0
            if r:
                t_depth[name].append(dt)
            if est.uses_contact:
                for k, probe in enumerate(probes):
                    if k:  # one probe at a time, each after the vision update
                        est.reset(task.bounds, np.random.default_rng(r))
                        est.update(frame)
                    t0 = time.perf_counter()
                    est.update(probe, probe.action)
                    dt = time.perf_counter() - t0
                    if r:
                        t_contact[name].append(dt)

    b = Bench("baselines")
    med = {("depth", n): float(np.median(v)) for n, v in t_depth.items()}
    med.update({("contact", n): float(np.median(v)) for n, v in t_contact.items()})
    for (obs, name), v in med.items():
        base = med.get((obs, "smc"))
        est_kind, _, variant = name.partition("[")
        params = {"estimator": est_kind, "observation": obs}
        if variant:
            params["variant"] = variant.rstrip("]")
        if args.quick:
            params["quick"] = True
        b.record("estimator_update", params, v, "s", baseline=None if name == "smc" else "smc",
                 baseline_value=None if name == "smc" else base,
                 repeats=repeats,
                 samples=len(t_depth[name]) if obs == "depth" else len(t_contact[name]))
    b.write()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
