"""BayesContact SMC and information-gain probing: wall times with the real likelihoods.

Records (bench/results/smc.json; unit s, medians after a warm-up):
- ``smc_vision_phase`` {N, frames, sweeps, beta_depth}: γ = 3 depth frames (the batched
  renderer's image of the default ``rectangle_teeth`` scenario at a fixed pose, plus 1 mm
  noise), SIR + 10 MH sweeps each, depth likelihood (eq. 6-7). Baseline ``pf``: the same
  update without MH (same N, same frames). Extra: position / yaw error of the estimate.
- ``smc_vision_tempered`` {N, frames}: the same 3 frames with ``sampler: tempered`` (adaptive
  tempering, full-target MH, symmetry jumps); baseline ``sir``: today's schedule (SIR + 5 MH
  sweeps, the tuning sweeps' setting) in the same run. Extra: likelihood evaluations (poses
  scored) per run of each, the tempering stages per frame, the estimate's errors.
- ``smc_vision_registration`` {N, frames, registration_share_initial}: the tempered sampler
  (the configs' settings) with ``registration_proposal: true`` (each frame registered, its pose
  and symmetry images in the independence proposal); baseline ``tempered``: the same without,
  run alternately in the same process. Extra: likelihood evaluations of each, the
  registration's own time, stages per frame, the estimate's errors. ``--only
  vision_registration`` (bench/results/smc_vision_registration.json).
- ``smc_vision_reuse`` {N, frames, cameras}: the tempered vision phase (the configs'
  settings) on 3 frames from 3 camera poses (a few mm apart), with today's reuse (each camera
  keeps its set-up profile renderer and observation arrays; each distinct pose scored once);
  baseline ``no_reuse``: the path before, in the same process, alternately (the kept set-ups
  dropped whenever the camera or the frame changes, every pose scored). Extra: depth poses
  scored by each, ``identical`` (the two estimates bit for bit), the 1-minute load average.
  ``--only vision_reuse`` (bench/results/smc_vision_reuse.json).
- ``smc_contact_update`` {N}: one contact-phase SIR update with the joint likelihood
  (quasistatic contact model) from a belief around the pose, observation synthesised from the
  model at the pose. Baseline ``joint_likelihood``: evaluating the joint likelihood alone on N
  hypotheses (ratio = SMC overhead).
- ``ig_select`` {K, A, contact_model}: Alg. 1 selection over |A| = 25 candidates (the batched
  pairwise pass). Baseline ``per_action``: the same selection with one pairwise_log_likelihood
  call per candidate (the path before the batching), run alternately in the same process.
  Extra: ``pairwise_only_s`` (the batched pairwise call alone), the 1-minute load average.
- ``ig_select_modes`` {K, A, candidates}: one probe choice with ``candidates.source: modes``
  (building the mode candidates, D(a) over the rim placements, plus Alg. 1 over them and the
  25-action grid) on the same two-mode belief; baseline ``local``: building the grid and
  Alg. 1 over it (today's default), run alternately in the same process. Extra: the candidate
  build alone (``candidates_s``), the 1-minute load average. ``--only ig_select_modes``
  (bench/results/smc_ig_select_modes.json).
Each record has ``target_s`` (the wall-time target on a 2-core machine, for the largest N/K).

Run: ``python bench/smc.py [--quick]`` (quick: one repeat, smaller N sweep);
``--only vision_tempered`` runs that record alone (bench/results/smc_vision_tempered.json),
``--only ig_select`` likewise (bench/results/smc_ig_select.json).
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

import bctoolkit.estimators.smc as smc_module  # noqa: E402
from bctoolkit.core.belief import ParticleBelief  # noqa: E402
from bctoolkit.core.config import ScenarioConfig, build  # noqa: E402
from bctoolkit.core.observations import DepthObservation  # noqa: E402
from bctoolkit.core.pose import wrap_yaw  # noqa: E402
from bctoolkit.core.task import TaskModel  # noqa: E402
from bctoolkit.likelihoods.contact_evidence import synthetic_observation  # noqa: E402
from bctoolkit.policies.base import CandidateConfig, candidate_actions, hypothesis_action  # noqa: E402

X_TRUE = np.array([0.5585, 0.0042, 0.9])  # a bench pose, not one of the experiment scenarios
BETA_DEPTH = 32.0


def setup():
    task = TaskModel.from_config(ScenarioConfig())
    depth = build("likelihood", {"kind": "depth"}, task)
    X_WC = task.observe_X_WC()
    depth.renderer.set_camera(task.intrinsics, X_WC)
    img = depth.renderer.render(X_TRUE[None])[0]
    rng = np.random.default_rng(0)
    frames = [DepthObservation.from_raw(img + rng.normal(0, 1e-3, img.shape) * (img > 0),
                                        task.intrinsics, X_WC) for _ in range(3)]
    joint = build("likelihood", {"kind": "joint"}, task)
    return task, depth, joint, frames


def local_belief(n, rng, yaw_modes=(0.0, np.pi)):
    """A post-vision-like belief: ±1.5 mm, ±0.05 rad around the pose, two yaw modes."""
    m = rng.choice(np.asarray(yaw_modes), size=n)
    p = X_TRUE + np.column_stack([rng.normal(0, 1.5e-3, n), rng.normal(0, 1.5e-3, n),
                                  m + rng.normal(0, 0.05, n)])
    p[:, 2] = wrap_yaw(p[:, 2])
    return ParticleBelief.uniform(p)


def bench_vision_phase(b: Bench, task, depth, frames, quick: bool, reps: int) -> None:
    """``smc_vision_phase``: 3 frames of SIR + 10 MH sweeps vs the same without MH (``pf``)."""
    for N in ((500, 2000) if quick else (500, 1000, 2000)):
        errs = {}

        def run(kind, N=N, errs=errs):
            cfg = {"kind": kind, "num_particles": N, "beta_depth": BETA_DEPTH}
            if kind == "smc":
                cfg["mh_sweeps"] = 10
            est = build("estimator", cfg, task)
            est._depth = depth  # share the renderer (its GL context and caches)
            est.reset(task.bounds, np.random.default_rng(len(errs)))
            for o in frames:
                d = est.update(o)
            e = est.estimate()
            errs[kind] = (float(np.linalg.norm(e[:2] - X_TRUE[:2])),
                          float(abs(wrap_yaw(e[2] - X_TRUE[2]))), d.get("mh_acceptance_mean"))

        t_pf = median_time(lambda: run("pf"), repeats=reps, warmup=0 if N > 500 else 1)
        t_smc = median_time(lambda: run("smc"), repeats=reps, warmup=0)
        b.record("smc_vision_phase", {"N": N, "frames": 3, "sweeps": 10, "beta_depth": BETA_DEPTH},
                 t_smc, "s", baseline="pf", baseline_value=t_pf,
                 target_s=10.0 if N == 2000 else None, pos_err_m=errs["smc"][0],
                 yaw_err_rad=errs["smc"][1], mh_acceptance=errs["smc"][2],
                 pf_pos_err_m=errs["pf"][0], pf_yaw_err_rad=errs["pf"][1])


def _vision_run(task, depth, frames, cfg, seed):
    est = build("estimator", cfg, task)
    est._depth = depth  # share the renderer (its GL context and caches)
    est.reset(task.bounds, np.random.default_rng(seed))
    calls = []
    inner = depth.log_likelihood

    def counted(poses, obs, action=None):
        calls.append(len(poses))
        return inner(poses, obs, action)

    depth.log_likelihood = counted
    try:
        diags = [est.update(o) for o in frames]
    finally:
        del depth.log_likelihood
    e = est.estimate()
    return diags, sum(calls), e


# the tempered sampler as configs/episode.yaml and the sweeps run it
TEMPERED = {"tempered_sweeps": 5, "tempered_sweeps_intermediate": 2, "independent_prob": 0.6,
            "vision_offset": True}


def bench_vision_tempered(b: Bench, task, depth, frames, quick: bool, reps: int) -> None:
    """``smc_vision_tempered``: sampler tempered (the configs' settings) vs the paper's SIR + 5
    MH sweeps, same frames."""
    for N in ((1000,) if quick else (500, 1000)):
        info = {}

        def run(sampler, N=N, info=info):
            cfg = {"kind": "smc", "num_particles": N, "beta_depth": BETA_DEPTH, "mh_sweeps": 5,
                   "sampler": sampler, **(TEMPERED if sampler == "tempered" else {})}
            diags, evals, e = _vision_run(task, depth, frames, cfg, len(info))
            info[sampler] = (evals, [d.get("stages") for d in diags], e)

        t_sir = median_time(lambda: run("sir"), repeats=reps, warmup=0)
        t_tmp = median_time(lambda: run("tempered"), repeats=reps, warmup=0)
        e = info["tempered"][2]
        b.record("smc_vision_tempered", {"N": N, "frames": 3, "beta_depth": BETA_DEPTH,
                                         **TEMPERED}, t_tmp,
                 "s", baseline="sir", baseline_value=t_sir,
                 likelihood_evals=info["tempered"][0], sir_likelihood_evals=info["sir"][0],
                 stages=info["tempered"][1],
                 pos_err_m=float(np.linalg.norm(e[:2] - X_TRUE[:2])),
                 yaw_err_rad=float(abs(wrap_yaw(e[2] - X_TRUE[2]))))


def moved_frames(task, depth, n: int = 3) -> list[DepthObservation]:
    """n noisy frames of X_TRUE from camera poses 4 mm apart in x (profile renderer)."""
    rng = np.random.default_rng(1)
    out = []
    for i in range(n):
        X_WC = task.observe_X_WC().copy()
        X_WC[0, 3] += 0.004 * (i - 1)
        depth.renderer.set_camera(task.intrinsics, X_WC)
        img = depth.renderer.render(X_TRUE[None])[0]
        out.append(DepthObservation.from_raw(img + rng.normal(0, 1e-3, img.shape) * (img > 0),
                                             task.intrinsics, X_WC))
    return out


def _no_reuse(depth):
    """The depth likelihood as before the reuse: its kept renderer set-ups dropped when the
    camera changes, its observation arrays when the frame changes (as one renderer and one
    observation cache did)."""
    inner, last = depth.log_likelihood, {"cam": None, "obs": None}

    def log_likelihood(poses, obs, action=None):
        cam = (obs.intrinsics, obs.X_WC.tobytes())
        if cam != last["cam"]:
            depth._renderers.clear()
        if cam != last["cam"] or obs is not last["obs"]:
            depth._prepared.clear()
        last["cam"], last["obs"] = cam, obs
        return inner(poses, obs, action)

    return log_likelihood


def bench_vision_reuse(b: Bench, task, quick: bool, reps: int) -> None:
    """``smc_vision_reuse``: the tempered vision phase with the set-up reuse and distinct-pose
    scoring vs without, 3 frames from 3 cameras, alternately in one process."""
    depth = build("likelihood", {"kind": "depth"}, task)
    frames = moved_frames(task, depth)
    all_rows = smc_module.on_distinct_rows
    for N in ((1000,) if quick else (500, 1000)):
        cfg = {"kind": "smc", "num_particles": N, "beta_depth": BETA_DEPTH, **TEMPERED}
        info = {}

        def run(reuse, cfg=cfg, info=info):
            if not reuse:
                smc_module.on_distinct_rows = lambda fn, x: fn(np.ascontiguousarray(x, float))
                depth.log_likelihood = _no_reuse(depth)
            try:
                _, evals, e = _vision_run(task, depth, frames, cfg, 7)
            finally:
                smc_module.on_distinct_rows = all_rows
                depth.__dict__.pop("log_likelihood", None)
            info[reuse] = (evals, e)

        t_old, t_new = _interleaved(lambda: run(False), lambda: run(True), reps)
        b.record("smc_vision_reuse", {"N": N, "frames": 3, "cameras": 3, **TEMPERED}, t_new,
                 "s", baseline="no_reuse", baseline_value=t_old, likelihood_evals=info[True][0],
                 no_reuse_likelihood_evals=info[False][0],
                 identical=bool(np.array_equal(info[True][1], info[False][1])),
                 load_avg_1min=os.getloadavg()[0])


def bench_vision_registration(b: Bench, task, depth, frames, quick: bool, reps: int) -> None:
    """``smc_vision_registration``: tempered + registration components vs tempered, same
    frames, run alternately."""
    for share0 in (0.0, 0.2):
        for N in ((1000,) if quick else (500, 1000)):
            info = {}

            def run(reg, N=N, info=info, share0=share0):
                cfg = {"kind": "smc", "num_particles": N, "beta_depth": BETA_DEPTH,
                       "sampler": "tempered", **TEMPERED, "registration_proposal": reg,
                       "registration_share_initial": share0}
                diags, evals, e = _vision_run(task, depth, frames, cfg, 7)
                reg_s = sum(d["timings"].get("registration", 0.0) for d in diags)
                info[reg] = (evals, [d.get("stages") for d in diags], e, reg_s,
                             [d.get("registration_components") for d in diags])

            t_reg, t_plain = _interleaved(lambda: run(True), lambda: run(False), reps)
            e = info[True][2]
            b.record("smc_vision_registration",
                     {"N": N, "frames": 3, "registration_share_initial": share0}, t_reg, "s",
                     baseline="tempered", baseline_value=t_plain,
                     likelihood_evals=info[True][0], tempered_likelihood_evals=info[False][0],
                     registration_s=info[True][3], stages=info[True][1],
                     tempered_stages=info[False][1], components=info[True][4],
                     pos_err_m=float(np.linalg.norm(e[:2] - X_TRUE[:2])),
                     yaw_err_rad=float(abs(wrap_yaw(e[2] - X_TRUE[2]))),
                     load_1min=os.getloadavg()[0])


def bench_contact_update(b: Bench, task, joint, quick: bool, reps: int) -> None:
    """``smc_contact_update``: one contact SIR update vs the joint likelihood alone."""
    a = hypothesis_action(task, X_TRUE + np.array([0.002, 0.0, 0.0]))
    obs = synthetic_observation(task, joint.model.simulate(X_TRUE[None], a), 0, a)
    for N in ((125, 500) if quick else (125, 250, 500)):
        rng = np.random.default_rng(N)
        prior = local_belief(N, rng)
        est = build("estimator", {"kind": "smc", "num_particles": N}, task)
        est._joint = joint
        est.reset(task.bounds, np.random.default_rng(1))

        def update(est=est, prior=prior):
            est.set_belief(prior)
            est.update(obs, a)

        t_upd = median_time(update, repeats=reps + 2)
        t_lik = median_time(lambda prior=prior: joint.log_likelihood(prior.poses, obs, a),
                            repeats=reps + 2)
        b.record("smc_contact_update", {"N": N, "contact_model": "quasistatic"}, t_upd, "s",
                 baseline="joint_likelihood", baseline_value=t_lik,
                 target_s=1.0 if N == 500 else None)


def bench_ig_select(b: Bench, task, joint, quick: bool, reps: int) -> None:
    """``ig_select``: Alg. 1 over 25 candidates, batched (one pairwise pass for all candidates)
    vs the per-action path (one pairwise_log_likelihood call per candidate) in the same run."""
    belief = local_belief(2000, np.random.default_rng(7))
    cands = candidate_actions(belief, task, CandidateConfig(center="mean"))
    assert len(cands) == 25
    for K in ((16, 64) if quick else (16, 32, 64)):
        pol = build("policy", {"kind": "info_gain", "top_k": K}, task)
        pol._lik = joint

        def per_action(pol=pol):
            ig = pol.scores(belief, cands, np.random.default_rng(0), batched=False)
            return cands[int(np.argmax(ig))]

        def batched(pol=pol):
            return pol.select(belief, cands, np.random.default_rng(0))

        t_ig, t_old = _interleaved(batched, per_action, reps + 4)
        assert per_action() == batched()
        top = belief.top_k(K).poses
        t_pair = median_time(lambda top=top: joint.pairwise_log_likelihoods(top, cands),
                             repeats=reps + 2)
        b.record("ig_select", {"K": K, "A": len(cands), "contact_model": "quasistatic"}, t_ig, "s",
                 baseline="per_action", baseline_value=t_old,
                 target_s=0.15 if K == 64 else None, pairwise_only_s=t_pair,
                 ig_max_nats=float(np.max(pol.last_scores)), load_avg_1min=os.getloadavg()[0])


def bench_ig_select_modes(b: Bench, task, joint, quick: bool, reps: int) -> None:
    """``ig_select_modes``: a probe choice (candidates + Alg. 1) with the mode candidates vs
    the local grid, alternately in the same run."""
    belief = local_belief(2000, np.random.default_rng(7))
    for K in ((64,) if quick else (16, 64)):
        pols = {src: build("policy", {"kind": "info_gain", "top_k": K,
                                      "candidates": {"source": src}}, task)
                for src in ("modes", "local")}
        for pol in pols.values():
            pol._lik = joint

        def choose(pol):
            return pol.select(belief, pol.candidates(belief), np.random.default_rng(0))

        modes, local = pols["modes"], pols["local"]
        t_modes, t_local = _interleaved(lambda m=modes: choose(m), lambda p=local: choose(p),
                                        reps + 4)
        cands = modes.candidates(belief)
        t_cand = median_time(lambda m=modes: m.candidates(belief), repeats=reps + 2)
        b.record("ig_select_modes", {"K": K, "A": len(cands), "candidates": "modes"}, t_modes,
                 "s", baseline="local", baseline_value=t_local,
                 target_s=0.15 if K == 64 else None, candidates_s=t_cand,
                 load_avg_1min=os.getloadavg()[0])


def _interleaved(f, g, repeats: int) -> tuple[float, float]:
    """Median wall times [s] of f and g, run alternately (a load change hits both alike)."""
    f(), g()
    tf, tg = [], []
    for _ in range(repeats):
        for fn, ts in ((f, tf), (g, tg)):
            t0 = time.perf_counter()
            fn()
            ts.append(time.perf_counter() - t0)
    return float(np.median(tf)), float(np.median(tg))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--only", choices=["vision_tempered", "vision_registration", "ig_select",
                                       "ig_select_modes", "vision_reuse"],
                    default=None,
                    help="run one record only")
    args = ap.parse_args()
    reps = 1 if args.quick else 3
    if args.only == "ig_select":  # its own results file, no renderer needed
        task = TaskModel.from_config(ScenarioConfig())
        b = Bench("smc_ig_select")
        bench_ig_select(b, task, build("likelihood", {"kind": "joint"}, task), args.quick, reps)
        b.write()
        return
    if args.only == "ig_select_modes":
        task = TaskModel.from_config(ScenarioConfig())
        b = Bench("smc_ig_select_modes")
        bench_ig_select_modes(b, task, build("likelihood", {"kind": "joint"}, task), args.quick,
                              reps)
        b.write()
        return
    if args.only == "vision_reuse":
        b = Bench("smc_vision_reuse")
        bench_vision_reuse(b, TaskModel.from_config(ScenarioConfig()), args.quick, reps)
        b.write()
        return
    task, depth, joint, frames = setup()
    if args.only == "vision_tempered":  # its own results file: smc.json stays whole
        b = Bench("smc_vision_tempered")
        bench_vision_tempered(b, task, depth, frames, args.quick, reps)
        b.write()
        return
    if args.only == "vision_registration":
        b = Bench("smc_vision_registration")
        bench_vision_registration(b, task, depth, frames, args.quick, reps)
        b.write()
        return
    b = Bench("smc")
    bench_vision_phase(b, task, depth, frames, args.quick, reps)
    bench_vision_tempered(b, task, depth, frames, args.quick, reps)
    bench_contact_update(b, task, joint, args.quick, reps)
    bench_ig_select(b, task, joint, args.quick, reps)
    bench_ig_select_modes(b, task, joint, args.quick, reps)
    b.write()


if __name__ == "__main__":
    t0 = time.perf_counter()
    main()
    print(f"total {time.perf_counter() - t0:.1f} s")
