"""Depth likelihood throughput (render + Eq. 6-7 score), batched vs Drake VTK, same run.

    python bench/depth_likelihood.py [--quick] [--profile]

Records (bench/results/depth_likelihood.json):
- ``depth_likelihood`` {renderer, N, H, W} in evals/s; batched records carry baseline "vtk"
  and the ratio. The VTK path renders one image at a time, so its rate does not depend on N:
  it is timed on min(N, 128) hypotheses, interleaved with the batched repeats.
- ``depth_likelihood_numpy`` the batched renderer with the NumPy scorer (``fused: false``).
- ``depth_likelihood_stride2`` (N = 1024): the optional ``pixel_stride: 2`` approximation.
- ``depth_likelihood_peak_memory`` {N, H, W} in MiB: tracemalloc peak of one batched call
  (host arrays) plus ``fbo_MiB``, the framebuffer (colour + depth) the GL driver holds.
- every throughput record carries ``evals_per_cpu_s`` (per second of process CPU time, all
  threads) and ``loadavg_1min``: the machine is shared, so wall-clock rates move with others' load.
- ``depth_likelihood_self_occlusion`` {N, H, W, roi}: the default likelihood with the peg on
  the tool composited (``self_occlusion: true``), baseline the same with ``false``, interleaved.
  ``occluded_fraction``: the hypotheses whose block may reach the peg's pixels (separating-axis
  test), drawn by the occluder shader; the rest, and every hypothesis when the fraction is 0,
  take the plain shader.
  ``--self-occlusion`` runs only these (bench/results/depth_likelihood_self_occlusion.json).
- ``depth_render_agreement``: fraction of pixels where both renderers hit that agree within
  1 mm (random prior poses at 64x64, per built-in geometry), with the hit-mask mismatch fraction;
  records with ``renderer: profile`` compare the profile ray caster with VTK the same way.
- ``depth_likelihood`` {renderer: profile}: the profile ray caster (fused scoring; compiled
  numba kernels on numba's threads; ``parallel: false`` one thread; ``backend: numpy`` the
  vectorised NumPy implementation), baseline VTK, with ``batched_value`` and
  ``ratio_to_batched`` from the same interleaved repeats.
  ``--profile`` runs only the throughput records at N = 1024 (64x64 and 128x128) and the
  profile renderer's agreement records into bench/results/depth_likelihood_profile.json.
"""

from __future__ import annotations

import os
import sys
import time
import tracemalloc
from functools import partial
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")
sys.path.insert(0, str(Path(__file__).resolve().parent))

import numpy as np  # noqa: E402
from _common import Bench  # noqa: E402

from bctoolkit.core.actions import PoseBounds  # noqa: E402
from bctoolkit.core.config import CameraConfig, build  # noqa: E402
from bctoolkit.core.observations import DepthObservation  # noqa: E402
from bctoolkit.core.task import TaskModel, look_at  # noqa: E402

TRUE = np.array([0.553, -0.004, 0.35])


def make_task(res: int, geometry: str = "rectangle_teeth") -> TaskModel:
    cam = CameraConfig(width=res, height=res)
    X_TC = np.eye(4)
    X_TC[:3, 3] = cam.p_TC
    X_TC[:3, :3] = look_at(cam.p_TC, cam.look_at_T)
    bounds = PoseBounds.around([0.55, 0.0, 0.0], 0.015)
    return TaskModel(build("geometry", {"kind": geometry}), bounds, cam.intrinsics(), X_TC,
                     np.array([0.55, 0.0, 0.0]), 0.01, 0.02, 5.0, 0.02, cam.observe_height)


def noisy_observation(task, rng) -> DepthObservation:
    """VTK render of TRUE with 1 mm Laplace noise and 3% dropouts (NaN)."""
    r = build("renderer", {"kind": "vtk"}, task)
    r.set_camera(task.intrinsics, task.observe_X_WC())
    d = r.render(TRUE)[0].astype(np.float64)
    d = d + rng.laplace(0.0, 1e-3, d.shape)
    d[rng.random(d.shape) < 0.03] = np.nan
    return DepthObservation.from_raw(d, task.intrinsics, task.observe_X_WC())


def timed(fn, cpu: list | None = None) -> float:
    """Wall time [s] of fn(); appends its process CPU time (all threads, incl. llvmpipe's) to
    cpu."""
    c0, t0 = time.process_time(), time.perf_counter()
    fn()
    t = time.perf_counter() - t0
    if cpu is not None:
        cpu.append(time.process_time() - c0)
    return t


def occluded_fraction(lik, P) -> tuple[float, int]:
    """(fraction of hypotheses whose block may reach the peg's pixels, i.e. drawn by the
    occluder shader; number of peg pixels) for the likelihood's current camera."""
    u0, v0, u1, v1 = lik.renderer.roi
    peg = lik.peg_depth(lik.task.intrinsics)
    if peg is None:
        return 0.0, 0
    win = peg[v0:v1, u0:u1] > 0
    frac = float(np.mean(lik.renderer._may_reach(P, win))) if win.any() else 0.0
    return frac, int(np.sum(peg > 0))


def self_occlusion_records(bench: Bench, rng, repeats: int) -> None:
    """Self-occlusion on vs off, same observation and hypotheses, interleaved repeats."""
    for res in (64, 128):
        task = make_task(res)
        obs = noisy_observation(task, rng)
        for roi in ("auto", "none"):
            on = build("likelihood", {"kind": "depth", "roi": roi}, task)
            off = build("likelihood", {"kind": "depth", "roi": roi, "self_occlusion": False},
                        task)
            for N in (1024, 4096):
                P = task.bounds.sample(N, rng)
                on.log_likelihood(P, obs)
                off.log_likelihood(P, obs)
                t_on, t_off = [], []
                load = os.getloadavg()[0]
                for _ in range(repeats):
                    t_on.append(timed(partial(on.log_likelihood, P, obs)))
                    t_off.append(timed(partial(off.log_likelihood, P, obs)))
                v_on, v_off = N / float(np.median(t_on)), N / float(np.median(t_off))
                frac, peg_pixels = occluded_fraction(on, P)
                bench.record("depth_likelihood_self_occlusion",
                             {"N": N, "H": res, "W": res, "roi": roi}, v_on, "evals/s",
                             baseline="self_occlusion false", baseline_value=v_off,
                             peg_pixels=peg_pixels, occluded_fraction=frac, loadavg_1min=load)
                print(f"self-occlusion {res}x{res} roi={roi} N={N}: on {v_on:.0f}/s, "
                      f"off {v_off:.0f}/s, ratio {v_on / v_off:.3f}, occluded fraction "
                      f"{frac:.2f}", flush=True)


LIKELIHOODS = {  # name -> depth likelihood config overrides (all timed in the same run)
    "batched": {"renderer": "batched"},
    "batched_numpy": {"renderer": "batched", "fused": False},
    "vtk": {"renderer": "vtk"},
    "profile": {"renderer": {"kind": "profile", "backend": "numba"}},
    "profile_serial": {"renderer": {"kind": "profile", "backend": "numba", "parallel": False}},
    "profile_numpy": {"renderer": {"kind": "profile", "backend": "numpy"}},
}


def interleaved_rates(likelihoods, P, obs, repeats: int) -> tuple[dict, dict]:
    """({name: evals/s}, {name: evals per CPU-second}) of every likelihood on P (VTK on at
    most 128 of them: its rate does not depend on N), medians of interleaved repeats."""
    Pv = P[: min(len(P), 128)]
    sets = {k: (Pv if k == "vtk" else P) for k in likelihoods}
    for k, L in likelihoods.items():  # warm-up (shaders, buffers, compiled kernels)
        L.log_likelihood(sets[k], obs)
    wall = {k: [] for k in likelihoods}
    cpu = {k: [] for k in likelihoods}
    for _ in range(repeats):
        for k, L in likelihoods.items():
            wall[k].append(timed(partial(L.log_likelihood, sets[k], obs), cpu[k]))
    rate = {k: len(sets[k]) / float(np.median(wall[k])) for k in likelihoods}
    per_cpu = {k: len(sets[k]) / float(np.median(cpu[k])) for k in likelihoods}
    return rate, per_cpu


def throughput_records(bench: Bench, task, obs, rng, N: int, repeats: int, likelihoods) -> None:
    """Evals/s of every renderer on N prior hypotheses, interleaved, baseline VTK; the
    batched call's peak host memory; at N = 1024 the stride-2 approximation."""
    res = task.intrinsics.width
    P = task.bounds.sample(N, rng)
    load = os.getloadavg()[0]
    v, c = interleaved_rates(likelihoods, P, obs, repeats)
    params = {"N": N, "H": res, "W": res}
    extra = {"loadavg_1min": load, "loadavg_1min_after": os.getloadavg()[0]}
    bench.record("depth_likelihood", {"renderer": "vtk", **params}, v["vtk"], "evals/s",
                 timed_on=min(N, 128), evals_per_cpu_s=c["vtk"], **extra)
    Lb = likelihoods["batched"]
    bench.record("depth_likelihood", {"renderer": "batched", **params}, v["batched"],
                 "evals/s", baseline="vtk", baseline_value=v["vtk"],
                 gl_renderer=Lb.renderer.gl_renderer, roi=list(Lb.renderer.roi),
                 evals_per_cpu_s=c["batched"], **extra)
    bench.record("depth_likelihood_numpy", {"renderer": "batched", **params},
                 v["batched_numpy"], "evals/s", baseline="vtk", baseline_value=v["vtk"])
    for k, rp in (("profile", {}), ("profile_serial", {"parallel": False}),
                  ("profile_numpy", {"backend": "numpy"})):
        bench.record("depth_likelihood", {"renderer": "profile", **rp, **params}, v[k],
                     "evals/s", baseline="vtk", baseline_value=v["vtk"],
                     batched_value=v["batched"], ratio_to_batched=v[k] / v["batched"],
                     evals_per_cpu_s=c[k], **extra)
    tracemalloc.start()
    Lb.log_likelihood(P, obs)
    peak = tracemalloc.get_traced_memory()[1] / 2**20
    tracemalloc.stop()
    fbo = Lb.renderer._fbo_key
    bench.record("depth_likelihood_peak_memory", params, peak, "MiB",
                 fbo_MiB=(fbo[0] * fbo[1] * 8 / 2**20) if fbo else None)
    if N == 1024:  # the optional approximation: every 2nd pixel in u and v
        Ls = build("likelihood", {"kind": "depth", "pixel_stride": 2}, task)
        Ls.log_likelihood(P, obs)
        ts = [timed(partial(Ls.log_likelihood, P, obs)) for _ in range(repeats)]
        bench.record("depth_likelihood_stride2", {"renderer": "batched", **params},
                     N / float(np.median(ts)), "evals/s", baseline="vtk",
                     baseline_value=v["vtk"], loadavg_1min=load)
    print(f"{res}x{res} N={N}: " + ", ".join(f"{k} {x:.0f}/s" for k, x in v.items())
          + f"; profile/vtk {v['profile'] / v['vtk']:.1f}, load {load:.1f}", flush=True)


def agreement_records(bench: Bench, renderers=("batched", "profile", "profile_numpy")) -> None:
    """Agreement of each renderer with VTK on random prior poses, every built-in geometry."""
    for g in ("rectangle_teeth", "rectangle", "ellipse", "ellipse_teeth", "arch"):
        task = make_task(64, g)
        n = 256 if g == "rectangle_teeth" else 64
        P = task.bounds.sample(n, np.random.default_rng(1))
        v = build("renderer", {"kind": "vtk"}, task).render(P)
        for kind in renderers:
            cfg = {"kind": "profile", "backend": "numpy"} if kind == "profile_numpy" else {
                "kind": kind}
            a = build("renderer", cfg, task).render(P)
            both = (a > 0) & (v > 0)
            frac = float(np.mean(np.abs(a - v)[both] < 1e-3))
            mism = float(np.mean((a > 0) != (v > 0)))
            params = {"geometry": g, "N": n, "H": 64, "W": 64, "tol_m": 1e-3}
            if kind != "batched":
                params.update({k: cfg[k] for k in cfg if k != "kind"}, renderer=cfg["kind"])
            bench.record("depth_render_agreement", params, frac, "fraction",
                         mask_mismatch_fraction=mism,
                         median_abs_error_m=float(np.median(np.abs(a - v)[both])))


def main(quick: bool = False) -> None:
    if "--self-occlusion" in sys.argv:
        bench = Bench("depth_likelihood_self_occlusion")
        self_occlusion_records(bench, np.random.default_rng(0), 5 if quick else 9)
        bench.write()
        return
    profile_only = "--profile" in sys.argv
    bench = Bench("depth_likelihood_profile" if profile_only else "depth_likelihood")
    rng = np.random.default_rng(0)
    repeats = 3 if quick else 7
    Ns = (256, 1024) if quick else (256, 1024, 4096)
    for res in (64, 128):
        task = make_task(res)
        obs = noisy_observation(task, rng)
        likelihoods = {k: build("likelihood", {"kind": "depth", **o}, task)
                       for k, o in LIKELIHOODS.items()}
        for N in (1024,) if profile_only else Ns:
            throughput_records(bench, task, obs, rng, N, repeats, likelihoods)
    if profile_only:
        agreement_records(bench, ("profile", "profile_numpy"))
        bench.write()
        return
    self_occlusion_records(bench, rng, repeats)
    agreement_records(bench)
    bench.write()


if __name__ == "__main__":
    main(quick="--quick" in sys.argv)
