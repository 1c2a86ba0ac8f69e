"""The SMC against exact grid posteriors: Gaussian-bump likelihood plugins that
ignore the image, the uniform prior on the bounds, the posterior after 1-3 frames (and probes)
on a fine grid, total variation on coarse 10 × 10 × 36 bins.

Thresholds (every seed): TV <= 2 × the i.i.d. floor (the mean TV of N exact i.i.d. draws over
the same bins, simulated at the same N, so it scales honestly with N); a two-mode split within
±0.05 of the exact one; the MAP in the heaviest mode. The default suite runs N = 500 on two
seeds, the slow suite N = 2000 on five (the issue's setting).
"""

from __future__ import annotations

import numpy as np
import pytest
from conftest import (  # noqa: F401  (GridBumps registers the _grid_bumps plugin)
    SIGMA,
    GridBumps,
    chains_in_target,
    coarse_hist,
    coarse_probs,
    fine_grid,
    iid_floor,
    tv,
)
from scipy.special import logsumexp

from bctoolkit.core.actions import ProbeAction
from bctoolkit.core.config import ScenarioConfig, build
from bctoolkit.core.observations import (
    CameraIntrinsics,
    ContactObservation,
    DepthObservation,
    StopReason,
)
from bctoolkit.core.pose import wrap_yaw
from bctoolkit.core.task import TaskModel

INTR = CameraIntrinsics.from_fov(4, 4, 0.6)
FRAME = DepthObservation(np.ones((4, 4)), INTR, np.eye(4))
C0 = np.array([0.55, 0.0, 0.0])  # the default bounds' centre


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
           "depth_likelihood": lik, "point_estimate": "map", "vision_offset": False, **est_cfg}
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
# the tempered sampler as the estimator's defaults run it (5 sweeps at the last stage of each
# update, 2 at the stages before, independence share 0.6), without the hand-eye offset nuisance,
# which the grid posterior does not have; cheaper settings fail the three-mode target
# (docs/decisions.md, 'Exact SMC: intermediate stages sweep less')
EXACT = {"sampler": "tempered"}


def check(out, two_mode_tol=0.05, tv_factor=2.0):
    for r in out:
        assert r["tv"] <= tv_factor * r["floor"], (r["k"], r["tv"], r["floor"])
        if len(r["modes"]) == 2:
            assert abs(r["modes"][0] - r["exact_modes"][0]) <= two_mode_tol, (r["k"], r["modes"])
        # the MAP lies in a heaviest mode (the C4 target has four, equally heavy)
        assert r["exact_modes"][r["map_mode"]] >= 0.99 * max(r["exact_modes"]), (r["k"], r)


# contact phase on a grid target: the twin's vision posterior, then two probes whose
# likelihood is one broad bump on the lighter mode (each probe multiplies the odds of the
# vision favourite by exp(-π²/(2·2.5²)) ≈ 0.45: 60/40 -> 40/60 -> 23/77)
PROBE_LIK = {"kind": "_grid_bumps", "modes": [TWIN["modes"][1]], "amplitudes": [1.0],
             "sigma": [3e-3, 3e-3, 2.5]}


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


# ----------------------------------------------------------------------------- the pieces
def test_next_exponent_keeps_the_ess_at_its_target():
    from bctoolkit.estimators.tempering import ess_of, next_exponent

    rng = np.random.default_rng(0)
    ell = -50.0 * rng.uniform(size=1000)
    lam = next_exponent(np.zeros(1000), ell, 0.0, 0.5)
    assert 0 < lam < 1
    assert ess_of(lam * ell) == pytest.approx(500, rel=1e-3)
    assert next_exponent(np.zeros(1000), ell * 1e-4, 0.0, 0.5) == 1.0  # flat: straight to 1


def test_mixture_proposal_density_matches_its_samples():
    from bctoolkit.estimators.tempering import MixtureProposal

    rng = np.random.default_rng(1)
    task = task_for(TWIN)
    b = task.bounds
    pop = np.concatenate([np.array(TWIN["modes"][0]) + rng.normal(0, [1e-3, 1e-3, 0.05],
                                                                 (300, 3)),
                          np.array(TWIN["modes"][1]) + rng.normal(0, [1e-3, 1e-3, 0.05],
                                                                 (200, 3))])
    pop[:, 2] = wrap_yaw(pop[:, 2])
    q = MixtureProposal.fit(pop, b.lo, b.hi, [1e-5, 1e-5, 1e-4])
    x = q.sample(200_000, rng)
    G = fine_grid(b)
    cell = np.prod((b.hi - b.lo) / np.array([60, 60, 360]))
    p = coarse_probs(q.log_density(G))
    h = coarse_hist(b, x[b.contains(x)], np.full(int(b.contains(x).sum()), 1.0 / len(x)))
    assert float(np.exp(logsumexp(q.log_density(G))) * cell) == pytest.approx(1.0, abs=0.01)
    assert tv(h / h.sum(), p) < 0.02


def test_full_target_mh_leaves_the_tempered_target_invariant():
    """Chains started in the exact twin target stay there after many sweeps (jumps,
    independence proposals and delayed acceptance by factor all on)."""
    from bctoolkit.estimators.tempering import MoveSettings, full_target_mh

    task = task_for(TWIN)
    b = task.bounds
    lik = GridBumps(GridBumps.Config(**bumps_cfg(TWIN)), task)
    rng = np.random.default_rng(2)
    tp, p = chains_in_target(lik, b, rng)
    x = tp.poses
    mv = MoveSettings(30, np.array([2e-5, 2e-5, 5e-4]), 0.5 * (b.hi - b.lo), np.array([np.pi]),
                      0.2, True, 2, 0.3, 0.5 * (b.lo + b.hi))
    full_target_mh(tp, [lik.log_likelihood] * 2, np.ones(2), b.log_density, mv, rng)
    assert np.mean(mv.stats["acceptance"]) > 0.2
    floor = iid_floor(p, len(x))
    assert tv(coarse_hist(b, tp.poses, np.full(len(x), 1 / len(x))), p) < 2 * floor
    m = mode_masses(tp.poses, np.ones(len(x)) / len(x), TWIN["modes"], SIGMA)
    assert m[0] == pytest.approx(0.6**2 / (0.6**2 + 0.4**2), abs=0.03)


def test_symmetry_jumps_follow_the_part():
    from bctoolkit.estimators.tempering import symmetry_jumps

    def jumps(kind, rtol):
        g = build("geometry", {"kind": kind})
        return sorted(np.round(np.mod(symmetry_jumps(g, rtol), 2 * np.pi), 4))

    assert jumps("rectangle", 0.25) == [round(np.pi, 4)]  # C2: never ±90°
    assert jumps("rectangle_teeth", 0.0) == []  # exact group C1
    assert jumps("rectangle_teeth", 0.25) == [round(np.pi, 4)]  # near-C2 (teeth: 7 %)
    assert len(jumps("ellipse_teeth", 0.25)) == 3  # near-C4 (20 % at 90°)


def test_yaw_modes_modulo_the_symmetry_and_the_true_mode():
    from bctoolkit.core.modes import mode_stats

    rng = np.random.default_rng(3)
    th = np.concatenate([rng.normal(0.3, 0.02, 700), rng.normal(0.3 + np.pi, 0.02, 250),
                         rng.normal(0.3 + np.pi / 2, 0.02, 50)])
    P = np.column_stack([np.zeros(1000), np.zeros(1000), wrap_yaw(th)])
    W = np.full(1000, 1e-3)
    c1 = mode_stats(P, W, 1, true_pose=[0, 0, 0.3 + np.pi])
    assert c1["n_modes"] == 3 and c1["true_mode"] == 1 and c1["true_mode_kept"]
    assert not c1["true_mode_heaviest"]
    assert [round(m["mass"], 3) for m in c1["modes"]] == [0.7, 0.25, 0.05]
    c2 = mode_stats(P, W, 2, true_pose=[0, 0, 0.3 + np.pi])  # C2: 0.3 and 0.3 + π are one
    assert c2["n_modes"] == 2 and c2["true_mode_heaviest"]
    assert c2["modes"][0]["mass"] == pytest.approx(0.95)
    far = mode_stats(P, W, 1, true_pose=[0, 0, -1.0])
    assert far["true_mode"] is None and not far["true_mode_kept"]


def test_belief_stats_record_the_true_mode():
    from bctoolkit.core.belief import ParticleBelief
    from bctoolkit.experiments.summary import belief_stats, mode_flags

    th = np.r_[np.full(90, 0.5), np.full(10, 0.5 - np.pi)]
    b = ParticleBelief(np.column_stack([np.zeros(100), np.zeros(100), th]), np.zeros(100))
    step = {"belief": belief_stats(b, 1, np.array([0.0, 0.0, 0.5 - np.pi]))}
    f = mode_flags(step)
    assert f["kept"] and not f["heaviest"] and f["mass"] == pytest.approx(0.1)
    assert f["n_modes"] == 2
    assert mode_flags({"belief": belief_stats(b, 1)}) is None  # no truth: no mode record


def test_tempered_warm_start_and_degenerate_weights():
    """set_belief: the given belief (kernel-smoothed) is the prior; a likelihood that is -inf
    at every particle re-explores from that prior with a DegenerateWeightsWarning."""
    from bctoolkit.core.belief import ParticleBelief
    from bctoolkit.estimators.smc import DegenerateWeightsWarning

    task = task_for(TWIN)
    est = build("estimator", {"kind": "smc", "num_particles": 300, "beta_depth": 1.0,
                              "depth_likelihood": bumps_cfg(TWIN), **EXACT}, task)
    est.reset(task.bounds, np.random.default_rng(0))
    rng = np.random.default_rng(1)
    start = np.array(TWIN["modes"][0]) + rng.normal(0, [1e-3, 1e-3, 0.05], (300, 3))
    est.set_belief(ParticleBelief.uniform(start))
    d = est.update(FRAME)
    assert d["sampler"] == "tempered" and d["degenerate"] is None
    assert np.allclose(est.estimate()[:2], TWIN["modes"][0][:2], atol=1.5e-3)

    class Nowhere:
        def log_likelihood(self, poses, obs=None, action=None):
            return np.full(len(poses), -np.inf)

    est._depth = Nowhere()
    with pytest.warns(DegenerateWeightsWarning):
        d = est.update(FRAME)
    assert d["degenerate"] == "reset_to_prior" and len(est.belief()) == 300
