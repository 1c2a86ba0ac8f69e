"""Contact metrics: the per-probe fidelity score and its distances (known answers)."""

import numpy as np
import pytest

from bctoolkit.metrics.contact import (
    chamfer_distance,
    distance_to_hull,
    hull_chamfer,
    probe_fidelity,
)

SQUARE_PATCH = np.array([[0.0, 0, 0], [-0.01, -0.01, 0], [0.01, -0.01, 0], [0.01, 0.01, 0],
                         [-0.01, 0.01, 0]])  # centre of pressure, then the patch corners


def test_distance_to_hull():
    sq = np.array([[0, 0], [0.01, 0], [0.01, 0.01], [0, 0.01]])
    assert distance_to_hull([0.005, 0.005], sq) == 0.0
    assert distance_to_hull([0.013, 0.005], sq) == pytest.approx(0.003)
    assert distance_to_hull([0.0, 0.0], np.zeros((0, 2))) == np.inf


def test_probe_fidelity_cases():
    pts = SQUARE_PATCH
    m = np.ones(5, bool)
    both_free = probe_fidelity(-0.01, False, None, -0.0101, False, pts, m)
    assert both_free.d_cop == 0.0 and both_free.ok()
    mismatch = probe_fidelity(-0.01, False, None, 0.0, True, pts, m)
    assert mismatch.d_cop == np.inf and not mismatch.ok() and not mismatch.ok(criterion="patch")
    # the true centre of pressure 4 mm from the predicted one but inside the predicted patch
    inside = probe_fidelity(1e-5, True, np.array([0.004, 0.0, 0.0]), 0.0, True, pts, m)
    assert inside.d_cop == pytest.approx(0.004) and inside.d_patch == 0.0
    assert not inside.ok() and inside.ok(criterion="patch")
    high = probe_fidelity(0.0, True, np.array([0.0, 0.0, 0.0]), 6e-4, True, pts, m)
    assert not high.ok() and not high.ok(criterion="patch")  # stop height off by 0.6 mm


def test_chamfer_distance_known_answers():
    P = np.array([[0.0, 0.0], [0.002, 0.0]])
    Q = np.array([[0.0, 0.001]])
    # P -> Q: 1 mm and √5 mm; Q -> P: 1 mm
    assert chamfer_distance(P, Q) == pytest.approx(0.5 * (0.5 * (1e-3 + np.sqrt(5) * 1e-3) + 1e-3))
    assert chamfer_distance(P, Q) == chamfer_distance(Q, P)
    assert chamfer_distance(np.zeros((0, 3)), np.zeros((0, 3))) == 0.0
    assert chamfer_distance(P, np.zeros((0, 2))) == np.inf
    # custom directed distances (e.g. to the other set's hull)
    d = chamfer_distance(P, Q, to_P=lambda X: np.zeros(len(X)), to_Q=lambda X: np.ones(len(X)))
    assert d == 0.5


def test_hull_chamfer_known_answers():
    sq = np.array([[0, 0], [0.01, 0], [0.01, 0.01], [0, 0.01]])
    assert hull_chamfer(sq, sq + [0, 0]) == pytest.approx(0.0, abs=1e-12)
    # sampling of either side does not matter: the square given by 4 corners or 400 points
    dense = np.random.default_rng(0).uniform(0, 0.01, (400, 2))
    dense = np.r_[dense, sq]
    assert hull_chamfer(sq, dense) == pytest.approx(0.0, abs=1e-12)
    # a square against its left half: half of A lies outside B at mean distance 2.5 mm
    half = np.array([[0, 0], [0.005, 0], [0.005, 0.01], [0, 0.01]])
    assert hull_chamfer(sq, half, h=1e-4) == pytest.approx(0.5 * 0.5 * 0.0025, rel=0.03)
    # two points 3 mm apart (degenerate hulls)
    assert hull_chamfer(np.array([[0.0, 0.0]]), np.array([[0.003, 0.0]])) == pytest.approx(0.003)
    assert hull_chamfer(np.zeros((0, 2)), np.zeros((0, 2))) == 0.0
    assert hull_chamfer(sq, np.zeros((0, 2))) == np.inf


def test_probe_fidelity_region():
    pts = SQUARE_PATCH
    region = pts[1:] * 0.98  # the world touches (almost) the whole predicted patch
    pf = probe_fidelity(0.0, True, np.array([0.008, 0.0, 0.0]), 1e-5, True, pts, np.ones(5, bool),
                        region)
    assert pf.d_region < 2e-4 and pf.ok(criterion="region") and not pf.ok()
    corner = np.array([[0.009, 0.009, 0.0], [0.01, 0.01, 0.0]])  # only a corner carries the load
    pf = probe_fidelity(0.0, True, corner[0], 1e-5, True, pts, np.ones(5, bool), corner)
    assert pf.d_region > 3e-3 and not pf.ok(criterion="region")
