"""Mode-discriminating probe candidates and the mode-aware stop (policies/modes.py)."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import fake_episode

from bctoolkit.core.actions import ProbeAction
from bctoolkit.core.belief import ParticleBelief
from bctoolkit.core.config import EpisodeConfig, ScenarioConfig, StopRuleConfig, build, validate
from bctoolkit.core.errors import ConfigError
from bctoolkit.core.pose import wrap_yaw
from bctoolkit.core.task import TaskModel
from bctoolkit.experiments.episode import run_episode
from bctoolkit.policies.base import CandidateConfig, candidate_actions
from bctoolkit.policies.modes import (
    belief_modes,
    mode_candidates,
    mode_representatives,
    mode_separation,
    mode_stop_test,
    peg_radius,
    rim_directions,
)

X0 = np.array([0.552, 0.003, 0.4])


def _task(kind="rectangle_teeth"):
    return TaskModel.from_config(ScenarioConfig(geometry={"kind": kind}))


def _bimodal(rng, n=400, sxy=1e-3, w_b=0.4, sep=np.pi, syaw=0.02, center=X0):
    """Two yaw modes ``sep`` apart (mass 1 - w_b at center's yaw, w_b at +sep), same xy."""
    m = np.where(rng.random(n) < w_b, sep, 0.0)
    p = center + np.column_stack([rng.normal(0, sxy, n), rng.normal(0, sxy, n),
                                  m + rng.normal(0, syaw, n)])
    p[:, 2] = wrap_yaw(p[:, 2])
    return ParticleBelief.uniform(p)


def _separation_of(pol, task, belief, actions):
    """D(a) of ``actions`` on 8 representatives per mode (more than the policy itself uses)."""
    C, Wc, ms, keep = belief_modes(belief, 1, 0.005, 4)
    reps, labels, w = mode_representatives(C, Wc, ms, keep, 8)
    assert len(keep) == 2 and set(labels.tolist()) == {0, 1}
    return mode_separation(pol.likelihood, reps, labels, w, actions)


@pytest.mark.parametrize("kind, seed", [("rectangle_teeth", 3), ("arch", 3),
                                        ("ellipse_teeth", 5)])
def test_bimodal_belief_chosen_probe_separates_modes_local_grid_does_not(kind, seed):
    """Two equal modes 180° apart, 1 mm position spread each, on C1 parts (the 180° mode is
    another hypothesis): IG over the mode candidates picks a placement whose predicted
    outcomes differ between the modes; IG over the ±4 mm grid around the MAP state picks one
    whose outcomes barely do."""
    task = _task(kind)
    pol = build("policy", {"kind": "info_gain", "candidates": {"source": "modes"}}, task)
    belief = _bimodal(np.random.default_rng(seed), w_b=0.5)
    chosen = pol.select(belief, pol.candidates(belief), np.random.default_rng(0))
    grid = candidate_actions(belief, task)  # today's A_dip: ±4 mm around the MAP state
    grid_best = grid[int(np.argmax(pol.scores(belief, grid, np.random.default_rng(0))))]
    d_chosen, d_grid = _separation_of(pol, task, belief, [chosen, grid_best])
    assert chosen not in grid
    assert d_chosen > 2.5 and d_grid < 1.5 and d_chosen > 2.5 * d_grid, (d_chosen, d_grid)


def test_mode_candidates_are_the_grid_for_one_mode_and_grid_plus_placements_for_two():
    task = _task("rectangle_teeth")
    pol = build("policy", {"kind": "info_gain", "candidates": {"source": "modes"}}, task)
    cfg = pol.cfg.candidates
    one = _bimodal(np.random.default_rng(1), w_b=0.0)
    assert pol.candidates(one) == candidate_actions(one, task, cfg)
    two = _bimodal(np.random.default_rng(1), w_b=0.4)
    cands = pol.candidates(two)
    grid = candidate_actions(two, task, cfg, radius=cfg.mode_grid_radius)
    assert cands[cfg.mode_candidates:] == grid and len(cands) == len(grid) + cfg.mode_candidates
    assert all(isinstance(a, ProbeAction) and a not in grid for a in cands[:cfg.mode_candidates])
    # old behaviour by config: source local is the grid alone
    local = build("policy", {"kind": "info_gain"}, task)
    assert local.candidates(two) == candidate_actions(two, task)


def test_mode_grid_radius_drops_the_grid_corners_only_while_multimodal():
    task = _task("rectangle_teeth")
    cfg = CandidateConfig(source="modes", mode_grid_radius=0.0045)
    pol = build("policy", {"kind": "info_gain", "candidates": cfg.model_dump()}, task)
    two = _bimodal(np.random.default_rng(2), w_b=0.4)
    cands = mode_candidates(two, task, pol.likelihood, cfg)
    assert len(cands) == cfg.mode_candidates + 21  # the 5 × 5 grid less its 4 corners
    full = candidate_actions(two, task, cfg)
    assert all(a in full for a in cands[cfg.mode_candidates:])
    one = _bimodal(np.random.default_rng(2), w_b=0.0)
    assert mode_candidates(one, task, pol.likelihood, cfg) == candidate_actions(one, task, cfg)


def test_rim_directions_of_a_rectangle_are_its_normals_and_corner_bisectors():
    u = rim_directions(_task("rectangle").geometry)
    ang = np.sort(np.round(np.rad2deg(np.arctan2(u[:, 1], u[:, 0]))) % 360)
    np.testing.assert_array_equal(ang, [0, 45, 90, 135, 180, 225, 270, 315])
    np.testing.assert_allclose(np.linalg.norm(u, axis=1), 1.0)


class _FixedPairwise:
    """A likelihood whose pairwise matrix is given (one block per action)."""

    def __init__(self, P):
        self.P = np.asarray(P, float)

    def pairwise_log_likelihoods(self, poses, actions):
        return np.repeat(self.P[None], len(actions), axis=0)


def test_mode_separation_known_answer_and_caps():
    P = np.array([[0.0, -1.0, -4.0],
                  [-2.0, -0.5, -np.inf],
                  [-3.0, -6.0, -1.0]])
    labels, w = np.array([0, 0, 1]), np.array([0.5, 0.3, 0.2])
    D = mode_separation(_FixedPairwise(P), np.zeros((3, 3)), labels, w, [ProbeAction(0, 0)] * 2,
                        cap=10.0)
    # cross-mode pairs (i, j): (0,2) (1,2) (2,0) (2,1); diff = P[i,i] - P[i,j], capped at 10
    num = 0.5 * 0.2 * 4.0 + 0.3 * 0.2 * 10.0 + 0.2 * 0.5 * 2.0 + 0.2 * 0.3 * 5.0
    den = 2 * (0.5 * 0.2 + 0.3 * 0.2)
    np.testing.assert_allclose(D, [num / den] * 2)


def test_mode_separation_needs_a_batched_pairwise_likelihood():
    with pytest.raises(ConfigError, match="policy.candidates.source"):
        mode_separation(object(), np.zeros((2, 3)), np.array([0, 1]), np.ones(2),
                        [ProbeAction(0, 0)])


# ----------------------------------------------------------------------------- the stop
def _tight(rng, n=500, sxy=1e-4, syaw=0.005, w_b=0.0):
    return _bimodal(rng, n=n, sxy=sxy, syaw=syaw, w_b=w_b)


def test_stop_rule_mass_and_spread_thresholds():
    task, cfg = _task("rectangle_teeth"), StopRuleConfig(rule="mode")
    stop, info = mode_stop_test(_tight(np.random.default_rng(0)), task, cfg)
    assert stop and info["mode_mass"] == pytest.approx(1.0)
    assert info["position_threshold"] == task.geometry.clearance
    assert info["yaw_threshold"] == pytest.approx(task.geometry.clearance
                                                  / peg_radius(task.geometry))
    # 3 % of the mass in the 180° mode: below mode_mass 0.99, above 0.95
    split = _tight(np.random.default_rng(0), n=1000, w_b=0.03)
    stop, info = mode_stop_test(split, task, cfg)
    assert not stop and 0.95 < info["mode_mass"] < 0.99 and info["n_modes"] == 2
    assert mode_stop_test(split, task, StopRuleConfig(rule="mode", mode_mass=0.95))[0]
    # one mode but 1 mm position spread (clearance 0.5 mm), or 0.1 rad yaw spread
    assert not mode_stop_test(_tight(np.random.default_rng(0), sxy=1e-3), task, cfg)[0]
    assert not mode_stop_test(_tight(np.random.default_rng(0), syaw=0.1), task, cfg)[0]
    loose = StopRuleConfig(rule="mode", position_spread=5e-3, yaw_spread=0.5)
    assert mode_stop_test(_tight(np.random.default_rng(0), sxy=1e-3, syaw=0.1), task, loose)[0]


def test_stop_rule_on_a_gaussian_belief():
    from bctoolkit.core.belief import GaussianBelief

    task = _task("rectangle_teeth")
    tight = GaussianBelief(X0, np.diag([1e-8, 1e-8, 1e-5]))
    wide = GaussianBelief(X0, np.diag([4e-6, 4e-6, 1e-5]))
    assert mode_stop_test(tight, task, StopRuleConfig(rule="mode"))[0]
    assert not mode_stop_test(wide, task, StopRuleConfig(rule="mode"))[0]


def _run(stop: dict, probes: int = 3):
    cfg = validate(EpisodeConfig, fake_episode(stop=stop, budget={"probes": probes}))
    return run_episode(cfg, None, record=False, figures=False, particles_k=0).summary


def test_episode_budget_caps_a_stop_that_never_fires():
    s = _run({"rule": "mode", "position_spread": 1e-9, "yaw_spread": 1e-9})
    assert s["num_probes"] == s["probes_used"] == s["probe_cap"] == 3
    assert s["stop_reason"] == "budget" and s["stop_rule"] == "mode"
    assert s["stop"]["position_threshold"] == 1e-9


def test_episode_stops_when_the_heaviest_mode_is_resolved():
    s = _run({"rule": "mode", "mode_mass": 0.5, "position_spread": 0.05, "yaw_spread": 3.0})
    assert s["probes_used"] == 0 and s["stop_reason"] == "belief_concentrated"
    assert s["stop"]["mode_mass"] >= 0.5
    s = _run({"rule": "mode", "mode_mass": 0.9, "position_spread": 1.5e-3, "yaw_spread": 0.5},
             probes=6)
    assert 0 < s["probes_used"] < 6 and s["stop_reason"] == "belief_concentrated"
    assert s["stop"]["mode_position_spread"] < 1.5e-3 and s["stop"]["mode_mass"] >= 0.9
    s = _run({"rule": "none"})
    assert s["probes_used"] == 3 and s["stop"] == {}


@pytest.mark.parametrize("stop, field", [
    ({"mode_mass": 0.0}, "stop.mode_mass"), ({"mode_mass": 1.5}, "stop.mode_mass"),
    ({"rule": "mass"}, "stop.rule"), ({"position_spread": -1e-3}, "stop.position_spread"),
    ({"yaw_spread": 0.0}, "stop.yaw_spread"), ({"mode_mas": 0.9}, "stop.mode_mas"),
])
def test_stop_config_errors_name_the_field(stop, field):
    with pytest.raises(ConfigError, match=field.replace(".", r"\.")):
        validate(EpisodeConfig, fake_episode(stop=stop))


@pytest.mark.parametrize("cands, field", [
    ({"source": "grid"}, "source"), ({"mode_shifts": [-0.001]}, "mode_shifts"),
    ({"max_modes": 1}, "max_modes"), ({"per_mode": 0}, "per_mode"),
    ({"mode_min_mass": 1.0}, "mode_min_mass"),
])
def test_candidate_config_errors_name_the_field(cands, field):
    with pytest.raises(ConfigError, match=field):
        build("policy", {"kind": "info_gain", "candidates": cands}, _task())


def test_modes_source_on_a_policy_that_does_not_build_it_is_a_config_error():
    task = _task()
    pol = build("policy", {"kind": "map", "candidates": {"source": "modes"}}, task)
    with pytest.raises(ConfigError, match="info_gain"):
        pol.candidates(_bimodal(np.random.default_rng(0)))


def test_exclude_repeats_drops_the_probe_already_taken_and_only_it():
    """With ``exclude_repeats`` the policy does not choose again the probe it already took
    (IG still ranks it first on the same belief), the next choice is IG's best of the rest,
    and a candidate set made only of repeats is kept whole; off, it repeats."""
    task = _task("arch")
    belief = _bimodal(np.random.default_rng(3), w_b=0.5)
    grid = candidate_actions(belief, task)
    on = build("policy", {"kind": "info_gain", "exclude_repeats": True}, task)
    off = build("policy", {"kind": "info_gain"}, task)
    ig = on.scores(belief, grid, np.random.default_rng(0))
    order = np.argsort(-ig)
    first = on.select(belief, grid, np.random.default_rng(0))
    assert first == grid[order[0]]
    second = on.select(belief, grid, np.random.default_rng(0))
    assert second != first
    rest = [a for a in grid if np.hypot(a.dx - first.dx, a.dy - first.dy) >= 1e-3
            or abs(wrap_yaw(a.dtheta - first.dtheta)) >= 0.05]
    assert second == rest[int(np.argmax(on.scores(belief, rest, np.random.default_rng(0))))]
    assert on.fresh([first]) == [first]  # nothing else left: the repeat stays available
    near = ProbeAction(first.dx + 5e-4, first.dy, first.dtheta)
    far = ProbeAction(first.dx + 2e-3, first.dy, first.dtheta)
    turned = ProbeAction(first.dx, first.dy, first.dtheta + 0.1)
    assert on.fresh([near, far, turned]) == [far, turned]
    assert [off.select(belief, grid, np.random.default_rng(0)) for _ in range(2)] == [first] * 2
