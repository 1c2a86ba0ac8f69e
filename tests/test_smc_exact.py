"""The SMC against exact grid posteriors (issue 14): Gaussian-bump likelihood plugins that
ignore the image, the uniform prior on the bounds, the posterior after 1-3 frames (and probes)
on a fine grid, total variation on coarse 10 × 10 × 36 bins.

Thresholds (every seed): TV <= 2 × the i.i.d. floor (the mean TV of N exact i.i.d. draws over
the same bins, simulated at the same N, so it scales honestly with N); a two-mode split within
±0.05 of the exact one; the MAP in the heaviest mode. The default suite runs N = 500 on two
seeds, the slow suite N = 2000 on five (the issue's setting).
"""

from __future__ import annotations

from typing import Literal

import numpy as np
import pytest
from scipy.special import logsumexp

from bctoolkit.core.actions import ProbeAction
from bctoolkit.core.config import PluginConfig, ScenarioConfig, build
from bctoolkit.core.observations import (
    CameraIntrinsics,
    ContactObservation,
    DepthObservation,
    StopReason,
)
from bctoolkit.core.pose import wrap_yaw
from bctoolkit.core.registry import register
from bctoolkit.core.task import TaskModel

SIGMA = (1.5e-3, 1.5e-3, 0.08)  # one frame's bump (m, m, rad)
FINE = (6, 6, 10)  # fine grid points per coarse bin (x, y, θ)
COARSE = (10, 10, 36)
INTR = CameraIntrinsics.from_fov(4, 4, 0.6)
FRAME = DepthObservation(np.ones((4, 4)), INTR, np.eye(4))
C0 = np.array([0.55, 0.0, 0.0])  # the default bounds' centre


@register("likelihood", "_grid_bumps")
class GridBumps:
    """log L(x) = log Σ_m a_m exp(-½ |(x - μ_m) / σ|²) (yaw wrapped); ignores the observation."""

    class Config(PluginConfig):
        kind: Literal["_grid_bumps"] = "_grid_bumps"
        modes: list[list[float]]
        amplitudes: list[float]
        sigma: list[float] = list(SIGMA)

    def __init__(self, cfg, task):
        self.mu = np.asarray(cfg.modes, dtype=np.float64)
        self.log_a = np.log(np.asarray(cfg.amplitudes, dtype=np.float64))
        self.sigma = np.asarray(cfg.sigma, dtype=np.float64)
        self.evals = 0

    def log_likelihood(self, poses, obs=None, action=None):
        self.evals += len(poses)
        d = np.asarray(poses)[:, None, :] - self.mu[None]
        d[..., 2] = wrap_yaw(d[..., 2])
        return logsumexp(self.log_a - 0.5 * np.sum((d / self.sigma) ** 2, axis=-1), axis=1)


def _mode(dx_mm, dy_mm, theta):
    return [C0[0] + 1e-3 * dx_mm, C0[1] + 1e-3 * dy_mm, float(wrap_yaw(theta))]


# per-frame amplitudes a_m = w_m^(1/3): the posterior after 3 frames has masses w
THREE = {"geometry": {"kind": "rectangle_teeth"},
         "modes": [_mode(5, -4, 0.6), _mode(-6, 3, -2.0), _mode(2, 8, 2.4)],
         "weights": [0.6, 0.3, 0.1], "power": 1 / 3}
# a yaw twin 180° apart, 60/40 after one frame (a_m = w_m), on a C1 part (near-C2 outline)
TWIN = {"geometry": {"kind": "rectangle_teeth"},
        "modes": [_mode(3, -2, 0.4), _mode(3, -2, 0.4 - np.pi)],
        "weights": [0.6, 0.4], "power": 1.0}
# four equal modes 90° apart on a C4 part (a square peg in the square block)
SQUARE = {"kind": "polygon", "outline": [[-0.01, -0.01], [0.01, -0.01], [0.01, 0.01],
                                         [-0.01, 0.01]]}
C4 = {"geometry": SQUARE,
      "modes": [_mode(-2, 4, 1.1 + k * np.pi / 2) for k in range(4)],
      "weights": [0.25] * 4, "power": 1.0}
TARGETS = {"three_mode": THREE, "yaw_twin": TWIN, "c4": C4}


def task_for(target) -> TaskModel:
    return TaskModel.from_config(ScenarioConfig(geometry=target["geometry"]))


def bumps_cfg(target, sigma=SIGMA):
    a = np.asarray(target["weights"]) ** target["power"]
    return {"kind": "_grid_bumps", "modes": target["modes"], "amplitudes": a.tolist(),
            "sigma": list(sigma)}


# ----------------------------------------------------------------------------- exact grid
def fine_grid(bounds):
    n = [c * f for c, f in zip(COARSE, FINE, strict=True)]
    axes = [bounds.lo[i] + (np.arange(n[i]) + 0.5) * (bounds.hi[i] - bounds.lo[i]) / n[i]
            for i in range(3)]
    return np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, 3)


def coarse_probs(log_post) -> np.ndarray:
    """Bin masses (10·10·36,) of a log density on the fine grid (midpoint rule)."""
    p = np.exp(log_post - log_post.max())
    p = p.reshape(COARSE[0], FINE[0], COARSE[1], FINE[1], COARSE[2], FINE[2])
    p = p.sum(axis=(1, 3, 5)).ravel()
    return p / p.sum()


def coarse_hist(bounds, poses, W) -> np.ndarray:
    idx = []
    for i in range(3):
        u = (poses[:, i] - bounds.lo[i]) / (bounds.hi[i] - bounds.lo[i])
        idx.append(np.clip((u * COARSE[i]).astype(int), 0, COARSE[i] - 1))
    flat = np.ravel_multi_index(idx, COARSE)
    return np.bincount(flat, weights=W, minlength=int(np.prod(COARSE)))


def tv(p, q) -> float:
    return 0.5 * float(np.abs(p - q).sum())


def iid_floor(p, n, reps=200, seed=0) -> float:
    """Mean TV of the empirical bin masses of n i.i.d. draws from p."""
    rng = np.random.default_rng(seed)
    return float(np.mean([tv(rng.multinomial(n, p) / n, p) for _ in range(reps)]))


def mode_masses(poses, W, modes, sigma) -> np.ndarray:
    """Mass of each mode: particles assigned to the nearest centre (σ-scaled distance)."""
    d = poses[:, None, :] - np.asarray(modes)[None]
    d[..., 2] = wrap_yaw(d[..., 2])
    near = np.argmin(np.sum((d / np.asarray(sigma)) ** 2, axis=-1), axis=1)
    return np.bincount(near, weights=W, minlength=len(modes))


# ----------------------------------------------------------------------------- runs
def run_target(target, n, seed, est_cfg, frames=3, probes=()):
    """Run the estimator through the public API; after each update the exact bin masses,
    the belief's bin masses, the exact and estimated mode masses and the MAP."""
    task = task_for(target)
    lik = bumps_cfg(target)
    cfg = {"kind": "smc", "num_particles": n, "beta_depth": 1.0, "beta_contact": 1.0,
           "depth_likelihood": lik, "point_estimate": "map", **est_cfg}
    if probes:
        cfg["joint_likelihood"] = probes[0]
    est = build("estimator", cfg, task)
    est.reset(task.bounds, np.random.default_rng(seed))
    G = fine_grid(task.bounds)
    depth = est.depth_likelihood
    log_post = np.zeros(len(G))
    out = []
    obs_seq = [FRAME] * frames + [contact_obs()] * (len(probes) and probes[1])
    for k, obs in enumerate(obs_seq):
        if isinstance(obs, DepthObservation):
            log_post = log_post + depth.log_likelihood(G, obs)
        else:
            log_post = log_post + est.joint_likelihood.log_likelihood(G, obs, obs.action)
        diag = est.update(obs)
        b = est.belief()
        p = coarse_probs(log_post)
        exact_modes = mode_masses(G, np.exp(log_post - logsumexp(log_post)), target["modes"],
                                  SIGMA)
        out.append({"k": k + 1, "tv": tv(coarse_hist(task.bounds, b.poses, b.weights), p),
                    "floor": iid_floor(p, n), "p": p, "diag": diag,
                    "modes": mode_masses(b.poses, b.weights, target["modes"], SIGMA),
                    "exact_modes": exact_modes,
                    "map_mode": int(np.argmax(mode_masses(est.estimate()[None], [1.0],
                                                          target["modes"], SIGMA)))})
    return out


def contact_obs():
    a = ProbeAction(0.0, 0.0, 0.0)
    return ContactObservation(np.array([0.0]), np.zeros((1, 6)), np.eye(4)[None],
                              StopReason.MAX_DISPLACEMENT, a)


TODAY = {"sampler": "sir"}
EXACT = {"sampler": "tempered"}


def check(out, two_mode_tol=0.05, tv_factor=2.0):
    for r in out:
        assert r["tv"] <= tv_factor * r["floor"], (r["k"], r["tv"], r["floor"])
        if len(r["modes"]) == 2:
            assert abs(r["modes"][0] - r["exact_modes"][0]) <= two_mode_tol, (r["k"], r["modes"])
        assert r["map_mode"] == int(np.argmax(r["exact_modes"])), (r["k"], r["modes"])


# contact phase on a grid target: the twin's vision posterior, then two probes whose
# likelihood is one broad bump on the lighter mode (the probes decide against the vision
# favourite)
PROBE_LIK = {"kind": "_grid_bumps", "modes": [TWIN["modes"][1]], "amplitudes": [1.0],
             "sigma": [3e-3, 3e-3, 0.5]}


@pytest.mark.parametrize("name", sorted(TARGETS))
@pytest.mark.parametrize("seed", [0, 1])
def test_exact_sampler_matches_grid_posterior(name, seed):
    check(run_target(TARGETS[name], 500, seed, EXACT))


@pytest.mark.parametrize("seed", [0, 1])
def test_exact_sampler_contact_phase_matches_grid_posterior(seed):
    check(run_target(TWIN, 500, seed, EXACT, frames=1, probes=(PROBE_LIK, 2)))


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(TARGETS))
@pytest.mark.parametrize("seed", range(5))
def test_exact_sampler_matches_grid_posterior_n2000(name, seed):
    check(run_target(TARGETS[name], 2000, 100 + seed, EXACT))


@pytest.mark.slow
@pytest.mark.parametrize("seed", range(5))
def test_exact_sampler_contact_phase_n2000(seed):
    check(run_target(TWIN, 2000, 100 + seed, EXACT, frames=3, probes=(PROBE_LIK, 2)))


def test_todays_sir_schedule_fails_the_grid_targets():
    """The literal SIR + MH schedule (``sampler: sir``) misses the twin's 60/40 split on at
    least one of three seeds after one frame (the issue's measurement)."""
    splits = [run_target(TWIN, 500, s, TODAY, frames=1)[0]["modes"][0] for s in range(3)]
    assert max(abs(s - 0.6) for s in splits) > 0.05, splits
