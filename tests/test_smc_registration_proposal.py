"""Registration results as independence-proposal components of the tempered sampler
(``registration_proposal``), against exact grid posteriors: a component must not bias the
masses (even centred on the lighter mode), and on a narrow target a component at the true mode
reaches it in fewer likelihood evaluations.

Grid targets as in the exact-SMC tests: Gaussian-bump likelihood plugins (``GridBumps``) that
ignore the image, the uniform prior, the exact posterior on a 60 × 60 × 360 grid, TV on
10 × 10 × 36 bins against the i.i.d. floor at the same N. The frame's registration is replaced
by fixed poses (``register_frame``), so the test knows the components.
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

from bctoolkit.core.config import ScenarioConfig, build
from bctoolkit.core.errors import ConfigError
from bctoolkit.core.observations import CameraIntrinsics, DepthObservation
from bctoolkit.core.pose import wrap_yaw
from bctoolkit.core.task import TaskModel
from bctoolkit.estimators.tempering import (
    MixtureProposal,
    RegistrationMixture,
    registration_centres,
)

FRAME = DepthObservation(np.ones((4, 4)), CameraIntrinsics.from_fov(4, 4, 0.6), np.eye(4))
C0 = np.array([0.55, 0.0, 0.0])


def _mode(dx_mm, dy_mm, theta):
    return [C0[0] + 1e-3 * dx_mm, C0[1] + 1e-3 * dy_mm, float(wrap_yaw(theta))]


# three modes not related by a yaw jump, masses 0.6 / 0.3 / 0.1 after three frames
THREE = {"modes": [_mode(5, -4, 0.6), _mode(-6, 3, -2.0), _mode(2, 8, 2.4)],
         "amplitudes": (np.array([0.6, 0.3, 0.1]) ** (1 / 3)).tolist(), "sigma": list(SIGMA)}
# a yaw twin 180° apart, 60/40 after one frame
TWIN = {"modes": [_mode(3, -2, 0.4), _mode(3, -2, 0.4 - np.pi)], "amplitudes": [0.6, 0.4],
        "sigma": list(SIGMA)}
# one narrow mode (0.5 mm, 1.1°), inside one coarse bin: a long ladder from the uniform prior
NARROW = {"modes": [_mode(-4.5, 7.5, 1.3)], "amplitudes": [1.0], "sigma": [5e-4, 5e-4, 0.02]}
EXACT = {"sampler": "tempered", "vision_offset": False}
REG = {**EXACT, "registration_proposal": True}  # the switch's defaults (MH moves only)
BRIDGE = {**REG, "registration_share_initial": 0.2}  # and a fifth of the first draw near r_m


def task() -> TaskModel:
    return TaskModel.from_config(ScenarioConfig(geometry={"kind": "rectangle_teeth"}))


def masses(poses, W, modes):
    d = poses[:, None, :] - np.asarray(modes)[None]
    d[..., 2] = wrap_yaw(d[..., 2])
    near = np.argmin(np.sum((d / np.asarray(SIGMA)) ** 2, axis=-1), axis=1)
    return np.bincount(near, weights=W, minlength=len(modes))


def run(target, n, seed, est_cfg, frames, registered=None):
    """Per frame: TV, the i.i.d. floor, the belief's and the exact mode masses, and the
    likelihood evaluations of the update; ``registered`` (M, 3) are the frames' registrations."""
    t = task()
    est = build("estimator", {"kind": "smc", "num_particles": n, "beta_depth": 1.0,
                              "depth_likelihood": {"kind": "_grid_bumps", **target},
                              "point_estimate": "map", **est_cfg}, t)
    if registered is not None:
        est.register_frame = lambda obs: np.atleast_2d(registered)  # the frame's registration
    est.reset(t.bounds, np.random.default_rng(seed))
    G = fine_grid(t.bounds)
    log_post, out = np.zeros(len(G)), []
    for _ in range(frames):
        log_post = log_post + est.depth_likelihood.log_likelihood(G, FRAME)
        evals0 = est.depth_likelihood.evals
        d = est.update(FRAME)
        b, p = est.belief(), coarse_probs(log_post)
        out.append({"tv": tv(coarse_hist(t.bounds, b.poses, b.weights), p),
                    "floor": iid_floor(p, n), "diag": d,
                    "evals": est.depth_likelihood.evals - evals0,
                    "modes": masses(b.poses, b.weights, target["modes"]),
                    "exact": masses(G, np.exp(log_post - logsumexp(log_post)), target["modes"])})
    return out


# ----------------------------------------------------------------------------- the pieces
def test_registration_centres_add_the_symmetry_images():
    r = registration_centres([[0.5, 0.0, 3.0]], np.array([np.pi, np.pi / 2]))
    assert r.shape == (3, 3) and np.allclose(r[:, :2], [0.5, 0.0])
    assert np.allclose(np.sort(np.mod(r[:, 2] - 3.0, 2 * np.pi)), [0.0, np.pi / 2, np.pi])
    assert np.all(np.abs(r[:, 2]) <= np.pi)


def test_registration_mixture_density_matches_its_samples():
    """q = (1 - ε) q_pop + ε (1/M) Σ N(r_m, Σ_r): its density integrates to 1 on the grid
    and its draws follow it (a component at the yaw seam θ = π too)."""
    rng = np.random.default_rng(1)
    b = task().bounds
    pop = np.array(TWIN["modes"][0]) + rng.normal(0, [1e-3, 1e-3, 0.05], (400, 3))
    base = MixtureProposal.fit(pop, b.lo, b.hi, [1e-5, 1e-5, 1e-4])
    q = RegistrationMixture(base, np.array([_mode(-5, 5, 3.1), _mode(4, 6, -1.0)]),
                            np.array([2e-3, 2e-3, 0.1]), 0.3)
    x = q.sample(100_000, rng)
    n = np.array([30, 30, 180])  # a midpoint grid of 5 × 5 × 5 per coarse bin
    axes = [b.lo[i] + (np.arange(n[i]) + 0.5) * (b.hi[i] - b.lo[i]) / n[i] for i in range(3)]
    G = np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, 3)
    lq = q.log_density(G)
    assert float(np.exp(logsumexp(lq)) * np.prod((b.hi - b.lo) / n)) == pytest.approx(1.0,
                                                                                     abs=0.01)
    p = np.exp(lq - lq.max()).reshape(10, 3, 10, 3, 36, 5).sum(axis=(1, 3, 5)).ravel()
    inside = b.contains(x)
    h = coarse_hist(b, x[inside], np.ones(int(inside.sum())))
    assert tv(h / h.sum(), p / p.sum()) < 0.03
    near = np.abs(wrap_yaw(x[:, 2] - 3.1)) < 0.3
    assert 0.1 < near.mean() < 0.2  # ε/2 of the draws near the first component


def test_registration_proposal_needs_a_task():
    est = build("estimator", {"kind": "smc", **REG}, None)
    est.reset(task().bounds, np.random.default_rng(0))
    with pytest.raises(ConfigError, match="registration_proposal"):
        est.register_frame(FRAME)


# ----------------------------------------------------------------------------- grid targets
@pytest.mark.parametrize("seed", [0, 1])
def test_component_on_the_lightest_mode_does_not_inflate_it(seed):
    """Three modes (exact 0.6 / 0.3 / 0.1), every frame registered on the 0.1 mode."""
    out = run(THREE, 500, seed, REG, 3, registered=THREE["modes"][2])
    for r in out:
        assert r["tv"] <= 2.0 * r["floor"], (r["tv"], r["floor"])
    assert out[-1]["diag"]["registration_components"] == 6  # 3 frames × (r, r + π)
    assert abs(out[-1]["modes"][2] - out[-1]["exact"][2]) < 0.04, out[-1]["modes"]


@pytest.mark.parametrize("seed", [0, 1])
def test_component_on_the_lighter_twin_keeps_the_split(seed):
    """Yaw twin 60/40, registered on the lighter mode (its image under the 180° jump is the
    heavier one, so the images must not double-count either). The split within 0.07 at
    N = 500 (the sampler's own spread there, without a component, is ±0.035); 0.05 at
    N = 2000 below."""
    r = run(TWIN, 500, seed, REG, 1, registered=TWIN["modes"][1])[0]
    assert r["tv"] <= 2.0 * r["floor"], (r["tv"], r["floor"])
    assert abs(r["modes"][0] - r["exact"][0]) <= 0.07, r["modes"]


@pytest.mark.slow
@pytest.mark.parametrize("seed", range(5))
def test_component_on_the_lighter_twin_n2000(seed):
    r = run(TWIN, 2000, 100 + seed, REG, 1, registered=TWIN["modes"][1])[0]
    assert r["tv"] <= 2.0 * r["floor"], (r["tv"], r["floor"])
    assert abs(r["modes"][0] - r["exact"][0]) <= 0.05, r["modes"]


@pytest.mark.slow
@pytest.mark.parametrize("seed", range(5))
def test_component_on_the_lightest_mode_n2000(seed):
    """N = 2000, seeds 100-104: the 0.1 mode is never inflated (mass <= exact + 0.04 after
    every frame). TV <= 2.25 × the floor: the sampler alone comes near 2 × on one of these
    seeds, and the component adds to that."""
    out = run(THREE, 2000, 100 + seed, REG, 3, registered=THREE["modes"][2])
    for r in out:
        assert r["modes"][2] <= r["exact"][2] + 0.04, (r["modes"], r["exact"])
        assert r["tv"] <= 2.25 * r["floor"], (r["tv"], r["floor"])


def test_component_at_the_true_mode_reaches_a_narrow_target_with_fewer_evaluations():
    """One narrow mode, one frame, N = 500: with the registration at the mode and a fifth of
    the first draw from it (the bridge from q_0), the update needs fewer likelihood
    evaluations and stages, and both end on the exact posterior."""
    plain = [run(NARROW, 500, s, EXACT, 1)[0] for s in (0, 1)]
    reg = [run(NARROW, 500, s, BRIDGE, 1, registered=NARROW["modes"][0])[0] for s in (0, 1)]
    for r in plain + reg:
        assert r["tv"] <= 2.0 * r["floor"], (r["tv"], r["floor"])
    assert max(r["evals"] for r in reg) < 0.7 * min(r["evals"] for r in plain), (
        [r["evals"] for r in reg], [r["evals"] for r in plain])
    assert max(r["diag"]["stages"] for r in reg) < min(r["diag"]["stages"] for r in plain)


def test_full_target_mh_with_a_registration_component_leaves_the_target_invariant():
    """Chains started in the exact twin target (squared, 0.69 / 0.31) stay there after many
    sweeps with a registration component on the lighter mode only (no image): the
    independence ratio carries q's density, so the component does not pull mass."""
    from bctoolkit.estimators.tempering import MoveSettings, full_target_mh

    t = task()
    b = t.bounds
    lik = GridBumps(GridBumps.Config(kind="_grid_bumps", **TWIN), t)
    rng = np.random.default_rng(2)
    tp, p = chains_in_target(lik, b, rng)
    x = tp.poses
    mv = MoveSettings(30, np.array([2e-5, 2e-5, 5e-4]), 0.5 * (b.hi - b.lo), np.array([np.pi]),
                      0.2, True, 2, 0.6, 0.5 * (b.lo + b.hi),
                      registration=np.array([TWIN["modes"][1]]), registration_share=0.5,
                      registration_sigma=np.array([1e-3, 1e-3, 0.05]))
    full_target_mh(tp, [lik.log_likelihood] * 2, np.ones(2), b.log_density, mv, rng)
    assert np.mean(mv.stats["acceptance"]) > 0.2
    assert tv(coarse_hist(b, tp.poses, np.full(len(x), 1 / len(x))), p) < 2 * iid_floor(p, 4000)
    m = masses(tp.poses, np.ones(len(x)) / len(x), TWIN["modes"])
    assert m[0] == pytest.approx(0.6**2 / (0.6**2 + 0.4**2), abs=0.03)


def test_registration_proposal_with_the_offset_nuisance_through_the_contact_phase():
    """With the hand-eye offset (6-D particles) the components propose x, and in the contact
    phase the coupled moves keep x + Δ: two frames on the twin, then two probes whose
    likelihood sits on the heavier mode; the estimate ends there."""
    from bctoolkit.core.actions import ProbeAction
    from bctoolkit.core.observations import ContactObservation, StopReason

    t = task()
    probe = {"kind": "_grid_bumps", "modes": [TWIN["modes"][0]], "amplitudes": [1.0],
             "sigma": [1e-3, 1e-3, 0.1]}
    est = build("estimator", {"kind": "smc", "num_particles": 300, "beta_depth": 1.0,
                              "depth_likelihood": {"kind": "_grid_bumps", **TWIN},
                              "joint_likelihood": probe, **REG, "vision_offset": True}, t)
    est.register_frame = lambda obs: np.atleast_2d(TWIN["modes"][1])
    est.reset(t.bounds, np.random.default_rng(0))
    diags = [est.update(FRAME) for _ in range(2)]
    assert [d["registration_components"] for d in diags] == [2, 4]
    assert all(d["timings"]["registration"] >= 0 for d in diags)
    assert est.belief().poses.shape == (300, 3) and len(diags[-1]["vision_offset_std"]) == 3
    a = ProbeAction(0.0, 0.0, 0.0)
    obs = ContactObservation(np.array([0.0]), np.zeros((1, 6)), np.eye(4)[None],
                             StopReason.MAX_DISPLACEMENT, a)
    for _ in range(2):
        d = est.update(obs)
    assert d["phase"] == "contact" and d["degenerate"] is None
    e = est.estimate()
    assert np.linalg.norm(e[:2] - TWIN["modes"][0][:2]) < 2e-3
    assert abs(wrap_yaw(e[2] - TWIN["modes"][0][2])) < 0.1
