"""A failed insertion as evidence, and the retry loop: the insertion likelihood's known
answers, the SMC's update on a synthetic two-cluster belief, the recovery loop on fakes (belief,
spiral, none), the spiral's geometry, the ``insert`` config section, and a Drake world that
inserts again after a jam."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import fake_episode, make_contact_task

from bctoolkit.core.belief import ParticleBelief
from bctoolkit.core.config import EpisodeConfig, InsertionConfig, build, load_config, validate
from bctoolkit.core.errors import ConfigError, ObservationError
from bctoolkit.core.interfaces import HasInsertionUpdate
from bctoolkit.core.pose import compose
from bctoolkit.experiments.episode import run_episode
from bctoolkit.experiments.insertion import (
    effective_recovery,
    insert_with_recovery,
    spiral_arc_length,
    spiral_offsets,
)
from bctoolkit.likelihoods.insertion import InsertionOutcome, log_p_outcome

X_HOLE = np.array([0.55, 0.002, 0.4])


@pytest.fixture(scope="module")
def rect():
    """(task, insertion likelihood) on the Rectangle (C2-symmetric, 0.5 mm clearance)."""
    task = make_contact_task("rectangle")
    return task, build("likelihood", {"kind": "insertion"}, task)


# ----------------------------------------------------------------------------- likelihood
def test_overhang_of_a_translated_rectangle_is_offset_minus_clearance(rect):
    task, lik = rect
    c = task.geometry.clearance
    for dx, dy in [(1.2e-3, 0.0), (0.0, -2.0e-3), (0.3e-3, 0.0)]:
        u = compose(X_HOLE, np.array([dx, dy, 0.0]))
        d = lik.overhang(X_HOLE[None], u)[0]
        assert d == pytest.approx(max(0.0, abs(dx) + abs(dy) - c), abs=1e-9)
    # the symmetric yaw fits as well as the true one
    assert lik.overhang(X_HOLE[None], compose(X_HOLE, np.array([0.0, 0.0, np.pi])))[0] < 1e-9


def test_failed_insertion_inside_the_clearance_gets_about_log_eps(rect):
    _, lik = rect
    cfg = lik.cfg
    obs = InsertionOutcome(X_HOLE.copy(), False, "force_limit")
    near = np.array([X_HOLE, compose(X_HOLE, np.array([0.2e-3, 0.0, 0.0]))])
    lp = lik.log_likelihood(near, obs)
    expected = np.log(cfg.eps + (1 - 2 * cfg.eps) / (1 + np.exp(cfg.capture / cfg.capture_width)))
    assert lp[0] == pytest.approx(expected, rel=1e-9) and lp[1] == pytest.approx(expected)
    assert np.all(lp < np.log(0.01))
    far = np.array([compose(X_HOLE, np.array([5e-3, 0.0, 0.0])),
                    compose(X_HOLE, np.array([0.0, 0.0, np.pi / 2])),  # a yaw the peg misses
                    X_HOLE + [0.2, 0.0, 0.0]])  # off the block
    assert np.all(np.abs(lik.log_likelihood(far, obs)) < 2 * cfg.eps)


def test_success_and_failure_probabilities_sum_to_one_and_stay_finite(rect):
    _, lik = rect
    rng = np.random.default_rng(3)
    P = X_HOLE + rng.normal(0, [1.5e-3, 1.5e-3, 0.3], size=(200, 3))
    lf = lik.log_likelihood(P, InsertionOutcome(X_HOLE, False))
    ls = lik.log_likelihood(P, InsertionOutcome(X_HOLE, True))
    np.testing.assert_allclose(np.exp(lf) + np.exp(ls), 1.0, atol=1e-12)
    d = np.array([0.0, 1e-3, np.inf, np.nan, -1.0])
    for success in (True, False):
        out = log_p_outcome(d, success, 8.5e-4, 1.4e-4, 1e-3)
        assert np.all(np.isfinite(out)) and np.all(out <= 0)
        assert np.all(out >= np.log(1e-3) - 1e-12)


def test_insertion_likelihood_refuses_other_observations(rect):
    _, lik = rect
    with pytest.raises(ObservationError, match="expected an InsertionOutcome"):
        lik.log_likelihood(X_HOLE[None], {"pose": X_HOLE, "success": False})


def test_success_probability_screen_matches_the_full_sum(rect):
    _, lik = rect
    rng = np.random.default_rng(5)
    P = X_HOLE + rng.normal(0, [2e-3, 2e-3, 0.05], size=(150, 3))
    W = rng.uniform(0.1, 1.0, size=150)
    cand = P[:6]
    got = lik.success_probability(P, W, cand)
    for k, u in enumerate(cand):
        full = np.exp(lik.log_likelihood(P, InsertionOutcome(u, True))) @ (W / W.sum())
        assert got[k] == pytest.approx(full, rel=1e-9, abs=1e-12)


# ----------------------------------------------------------------------------- SMC update
def _two_clusters(rng, n=300):
    """Equal-weight clusters A (at X_HOLE) and B (3 mm away in x), 0.1 mm / 0.01 rad spread."""
    A = X_HOLE + rng.normal(0, [1e-4, 1e-4, 0.01], size=(n // 2, 3))
    B = compose(X_HOLE, np.array([3e-3, 0.0, 0.0])) + rng.normal(0, [1e-4, 1e-4, 0.01],
                                                                 size=(n - n // 2, 3))
    return np.vstack([A, B]), B.mean(axis=0)


def _mass_near(belief, centre, radius=1e-3):
    near = np.hypot(*(belief.poses[:, :2] - centre[:2]).T) < radius
    return float(belief.weights[near].sum())


@pytest.mark.parametrize("sampler", ["sir", "tempered"])
def test_failed_insertion_moves_mass_from_cluster_a_to_b(sampler):
    task = make_contact_task("rectangle")
    est = build("estimator", {"kind": "smc", "num_particles": 300, "sampler": sampler,
                              "mh_sweeps_insertion": 2, "tempered_sweeps_contact": 1}, task)
    assert isinstance(est, HasInsertionUpdate)
    rng = np.random.default_rng(11)
    est.reset(task.bounds, rng)
    poses, centre_b = _two_clusters(rng)
    est.set_belief(ParticleBelief(poses, np.zeros(len(poses))))
    assert _mass_near(est.belief(), X_HOLE) == pytest.approx(0.5)
    diag = est.update_insertion(X_HOLE.copy(), False, "force_limit")
    assert diag["phase"] == "insertion"
    b = est.belief()
    # B takes most of the mass; what stays near A lies beyond the capture (the step's kernel)
    assert _mass_near(b, centre_b) > 0.75 and _mass_near(b, X_HOLE, 5e-4) < 0.02
    retry = est.insertion_pose()
    assert np.hypot(*(retry[:2] - centre_b[:2])) < 5e-4


def test_successful_insertion_keeps_the_cluster_it_fits():
    task = make_contact_task("rectangle")
    est = build("estimator", {"kind": "smc", "num_particles": 300, "mh_sweeps_insertion": 0},
                task)
    rng = np.random.default_rng(12)
    est.reset(task.bounds, rng)
    poses, centre_b = _two_clusters(rng)
    est.set_belief(ParticleBelief(poses, np.zeros(len(poses))))
    est.update_insertion(centre_b, True)
    b = est.belief()  # within the capture reach of B (clearance + d_0 ≈ 1.35 mm)
    assert _mass_near(b, centre_b, 1.5e-3) > 0.97 and _mass_near(b, X_HOLE) < 0.01


# ----------------------------------------------------------------------------- retry loop
class _Adapter:
    """Fails its first ``jams`` insertions, then succeeds; records the commanded poses."""

    def __init__(self, jams):
        self.jams, self.poses = jams, []

    def insert(self, pose):
        self.poses.append(np.asarray(pose, float).copy())
        ok = len(self.poses) > self.jams
        return {"success": ok, "reason": "success" if ok else "force_limit", "final_depth": 0.0}


class _Estimator:
    """Estimate X_HOLE; the insertion update shifts the retry pose by 1 mm in y per failure."""

    def __init__(self):
        self.failures = []

    def estimate(self):
        return X_HOLE.copy()

    def update_insertion(self, pose, success, reason=""):
        self.failures.append((np.asarray(pose).copy(), success, reason))
        return {"ess": 10.0, "log_evidence": -2.0}

    def insertion_pose(self):
        return X_HOLE + [0.0, 1e-3 * len(self.failures), 0.0]


class _Parametric:
    def estimate(self):
        return X_HOLE.copy()


def _score(pose):
    return {"pos_err_m": float(np.hypot(*(pose[:2] - X_HOLE[:2])))}


def test_belief_recovery_updates_on_each_failure_and_retries_at_its_pose():
    ad, est = _Adapter(jams=2), _Estimator()
    res = insert_with_recovery(ad, est, InsertionConfig(), 5e-4, _score)
    assert res["success"] and not res["first_success"] and len(res["attempts"]) == 3
    assert res["recovery"] == "belief"
    assert [f[1:] for f in est.failures] == [(False, "force_limit")] * 2
    np.testing.assert_allclose(ad.poses[1], X_HOLE + [0, 1e-3, 0])
    np.testing.assert_allclose(ad.poses[2], X_HOLE + [0, 2e-3, 0])
    np.testing.assert_allclose(est.failures[1][0], ad.poses[1])
    assert res["attempts"][1]["update"]["ess"] == 10.0
    assert res["attempts"][2]["pos_err_m"] == pytest.approx(2e-3)


def test_attempts_stop_at_max_attempts_and_none_tries_once():
    ad = _Adapter(jams=10)
    res = insert_with_recovery(ad, _Estimator(), InsertionConfig(max_attempts=4), 5e-4, _score)
    assert not res["success"] and len(ad.poses) == 4 and res["reason"] == "force_limit"
    ad = _Adapter(jams=1)
    res = insert_with_recovery(ad, _Estimator(), InsertionConfig(recovery="none"), 5e-4, _score)
    assert not res["success"] and len(ad.poses) == 1


def test_estimators_without_the_update_search_on_the_spiral():
    assert effective_recovery("belief", _Parametric()) == "spiral"
    assert effective_recovery("belief", _Estimator()) == "belief"
    ad = _Adapter(jams=2)
    res = insert_with_recovery(ad, _Parametric(), InsertionConfig(), 5e-4, _score)
    assert res["recovery"] == "spiral" and res["recovery_requested"] == "belief"
    off = spiral_offsets(2, 5e-4)
    for k in (1, 2):
        np.testing.assert_allclose(ad.poses[k], X_HOLE + [off[k - 1, 0], off[k - 1, 1], 0.0])
    with pytest.raises(ConfigError, match="insert.spiral_pitch"):
        insert_with_recovery(_Adapter(1), _Parametric(), InsertionConfig(), 0.0, _score)


# ----------------------------------------------------------------------------- spiral
def test_spiral_points_are_a_pitch_apart_along_an_archimedean_spiral():
    b, n = 5e-4, 40
    p = spiral_offsets(n, b)
    assert p.shape == (n, 2)
    r = np.hypot(p[:, 0], p[:, 1])
    phi = np.unwrap(np.arctan2(p[:, 1], p[:, 0]))
    phi = phi + 2 * np.pi * np.round((2 * np.pi * r[0] / b - phi[0]) / (2 * np.pi))
    np.testing.assert_allclose(r, b * phi / (2 * np.pi), rtol=1e-9)  # r = b φ / 2π
    assert np.all(np.diff(phi) > 0)
    np.testing.assert_allclose(spiral_arc_length(phi, b), b * np.arange(1, n + 1), rtol=1e-9)
    chords = np.hypot(*np.diff(np.vstack([[0, 0], p]), axis=0).T)
    assert np.all(chords <= b + 1e-12) and np.all(chords[5:] > 0.95 * b)
    # the turns are one pitch apart: the radius grows by b per revolution
    r_of = np.interp(phi[-1] - 2 * np.pi, phi, r)
    assert r[-1] - r_of == pytest.approx(b, rel=1e-6)
    assert spiral_offsets(0, b).shape == (0, 2)


# ----------------------------------------------------------------------------- config
def test_insert_section_validates_and_accepts_the_old_flag():
    assert load_config(EpisodeConfig, None, ["insert=false"]).insert.enabled is False
    cfg = load_config(EpisodeConfig, None, ["insert.max_attempts=5", "insert.recovery=spiral",
                                            "insert.spiral_pitch=0.001"])
    assert (cfg.insert.max_attempts, cfg.insert.recovery, cfg.insert.spiral_pitch) == (
        5, "spiral", 0.001)
    assert EpisodeConfig().insert == InsertionConfig(enabled=True, max_attempts=3,
                                                     recovery="belief")
    for bad, match in [({"max_attempts": 0}, "insert.max_attempts"),
                       ({"max_attempts": True}, "insert.max_attempts"),
                       ({"recovery": "wiggle"}, "insert.recovery"),
                       ({"spiral_pitch": -1e-3}, "insert.spiral_pitch"),
                       ({"retries": 2}, "insert.retries")]:
        with pytest.raises(ConfigError, match=match):
            validate(EpisodeConfig, {"insert": bad})


# ----------------------------------------------------------------------------- episode
def test_episode_reports_first_attempt_and_within_attempts(tmp_path):
    base = fake_episode(scenario={"geometry": {"kind": "fake_square"},
                                  "world": {"kind": "fake_jam_world", "jams": 1},
                                  "hole_pose": [0.551, -0.002, 0.4]},
                        estimator={"kind": "fake_pf_insert", "num_particles": 300,
                                   "retry_offset": [1e-4, 0.0, 0.0]})
    out = {}
    for recovery in ("belief", "spiral", "none"):
        cfg = validate(EpisodeConfig, {**base, "insert": {"recovery": recovery}})
        out[recovery] = run_episode(cfg, None, record=False, figures=False).summary
    for rec in ("belief", "spiral"):
        s = out[rec]
        assert (s["inserted"], s["inserted_first_attempt"], s["insert_attempts"]) == (
            True, False, 2)
        assert s["insert_recovery"] == rec
    s = out["none"]
    assert (s["inserted"], s["inserted_first_attempt"], s["insert_attempts"]) == (False, False, 1)
    att = out["belief"]["insertion"]["attempts"]
    np.testing.assert_allclose(att[1]["pose"], np.asarray(att[0]["pose"]) + [1e-4, 0, 0])
    # the first attempt, and the summary's final estimate, are the same in every mode
    for rec in ("spiral", "none"):
        np.testing.assert_allclose(out[rec]["estimate"], out["belief"]["estimate"])
    off = spiral_offsets(1, 5e-4)[0]  # the fake square's clearance
    np.testing.assert_allclose(out["spiral"]["insertion"]["attempts"][1]["pose"],
                               np.asarray(att[0]["pose"]) + [off[0], off[1], 0.0])


# ----------------------------------------------------------------------------- Drake world
def test_drake_world_inserts_again_after_a_jam():
    pytest.importorskip("pydrake")
    from bctoolkit.core.config import ScenarioConfig
    from bctoolkit.core.task import TaskModel

    hole = [0.553, -0.004, 0.4]
    sc = validate(ScenarioConfig, {"hole_pose": hole, "geometry": {"kind": "rectangle"},
                                   "world": {"kind": "drake_iiwa"}})
    task = TaskModel.from_config(sc)
    ad = build("adapter", sc.world, sc, task, np.random.default_rng(7))
    try:
        jam = ad.insert(compose(np.asarray(hole), np.array([2.5e-3, 0.0, 0.0])))
        assert not jam.success and jam.reason == "force_limit"
        again = ad.insert(np.asarray(hole))
        assert again.success, again
    finally:
        ad.close()


# ----------------------------------------------------------------------------- report
def test_report_shows_first_attempt_and_within_attempts(tmp_path):
    import csv

    import yaml

    from bctoolkit.experiments.report import write_report
    from bctoolkit.experiments.store import ResultsStore

    outcomes = {"BC-IG": [(True, True), (False, True), (False, False)],  # (first, within)
                "GTSAM": [(True, True)] * 3}
    steps = [{"index": 0, "phase": "prior", "add_s_m": 0.02, "add_m": 0.03, "pos_err_m": 0.01,
              "rot_err_rad": 1.5, "rot_err_sym_rad": 1.0},
             {"index": 1, "phase": "vision", "frame": 1, "add_s_m": 0.001, "add_m": 0.001,
              "pos_err_m": 5e-4, "rot_err_rad": 0.01, "rot_err_sym_rad": 0.01}]
    with ResultsStore(tmp_path) as st:
        for m, outs in outcomes.items():
            for i, (first, within) in enumerate(outs):
                st.append({"key": f"rect-{m}-{i}", "status": "ok", "method": m,
                           "geometry": "rect", "pose_index": i, "seed": 0, "episode_dir": None,
                           "summary": {"add_s_m": 1e-3, "add_m": 1e-3, "pos_err_m": 5e-4,
                                       "rot_err_rad": 0.01, "rot_err_sym_rad": 0.01,
                                       "inserted": within, "inserted_first_attempt": first,
                                       "insert_attempts": 1 if first else 3, "num_probes": 2,
                                       "probes_to_add_s_2mm": None, "wall_s": 1.0,
                                       "timings": {}},
                           "steps": steps})
    sweep = {"name": "fixture", "seeds": [0], "poses": {"count": 3, "seed": 2026},
             "protocol": {"tuning": {"pose_seed": 7, "count": 1, "seeds": [100]}},
             "resolved": {"methods": list(outcomes), "table_poses": [[0.55, 0, 0]],
                          "tuning_poses": [[0.549, 0.001, 0.3]]},
             "report": {"ours": "BC-IG", "parametric": "GTSAM", "vision_baseline": "GTSAM",
                        "others": []}}
    (tmp_path / "sweep.yaml").write_text(yaml.safe_dump(sweep))
    md = write_report(tmp_path).read_text()
    with open(tmp_path / "table1.csv") as f:
        rows = {r["method"]: r for r in csv.DictReader(f)}
    assert (rows["BC-IG"]["insert_success"], rows["BC-IG"]["insert_first_success"]) == ("2", "1")
    assert rows["GTSAM"]["insert_first_success"] == "3"
    # k/n with its Wilson 95 % interval (2/3: 21-94 %, 1/3: 6-79 %, 3/3: 44-100 %)
    assert "| BC-IG | 2/3 [21–94%] (1st 1/3 [6–79%]) | 2/3 [21–94%] (1st 1/3 [6–79%]) |" in md
    assert "| GTSAM | 3/3 [44–100%] | 3/3 [44–100%] |" in md
