"""Centre of pressure of a resultant wrench and the per-probe fidelity score (known answers)."""

import numpy as np
import pytest

from bctoolkit.metrics.contact import (
    centre_of_pressure,
    distance_to_hull,
    hull_chamfer,
    probe_fidelity,
)


def wrench(points, forces):
    P, F = np.asarray(points, float), np.asarray(forces, float)
    return F.sum(0), np.cross(P, F).sum(0)


def test_vertical_point_forces_give_the_force_weighted_mean():
    rng = np.random.default_rng(0)
    P = np.c_[rng.uniform(-0.02, 0.02, (5, 2)), np.full(5, 0.7)]
    F = np.c_[np.zeros((5, 2)), rng.uniform(0.5, 3.0, 5)]
    f, M = wrench(P, F)
    c = centre_of_pressure(f, M, 0.7)
    np.testing.assert_allclose(c, (P * F[:, 2:]).sum(0) / F[:, 2].sum(), atol=1e-12)


def test_a_patch_moment_shifts_the_centre_and_a_slanted_force_meets_the_plane():
    # a 10 N upward force at the origin plus a pure moment of 0.02 N·m about +x: the line of
    # action moves to y = +2 mm (M_x = y f_z)
    c = centre_of_pressure([0, 0, 10.0], [0.02, 0, 0], 0.0)
    np.testing.assert_allclose(c, [0, 0.002, 0], atol=1e-12)
    # a slanted force through (0.01, 0, 0.05): where its line crosses z = 0
    p, f = np.array([0.01, 0, 0.05]), np.array([1.0, 0.0, 5.0])
    c = centre_of_pressure(f, np.cross(p, f), 0.0)
    np.testing.assert_allclose(c, p - 0.05 / 5.0 * f, atol=1e-12)
    assert abs(c[2]) < 1e-12


def test_lateral_force_uses_the_hint_and_zero_force_is_none():
    p, f = np.array([0.0, 0.01, 0.3]), np.array([2.0, 0.0, 0.0])
    c = centre_of_pressure(f, np.cross(p, f), 0.0, p_hint_F=[0.05, 0.0, 0.0])
    np.testing.assert_allclose(c, [0.05, 0.01, 0.3], atol=1e-12)  # on the line, nearest the hint
    assert centre_of_pressure([0, 0, 0], [0, 0, 0], 0.0) is None


def test_distance_to_hull():
    sq = np.array([[0, 0], [0.01, 0], [0.01, 0.01], [0, 0.01]])
    assert distance_to_hull([0.005, 0.005], sq) == 0.0
    assert distance_to_hull([0.013, 0.005], sq) == pytest.approx(0.003)
    assert distance_to_hull([0.0, 0.0], np.zeros((0, 2))) == np.inf


def test_probe_fidelity_cases():
    pts = np.array([[0.0, 0, 0], [-0.01, -0.01, 0], [0.01, -0.01, 0], [0.01, 0.01, 0], [-0.01, 0.01, 0]])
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
    pts = np.array([[0.0, 0, 0], [-0.01, -0.01, 0], [0.01, -0.01, 0], [0.01, 0.01, 0], [-0.01, 0.01, 0]])
    region = pts[1:] * 0.98  # the world touches (almost) the whole predicted patch
    pf = probe_fidelity(0.0, True, np.array([0.008, 0.0, 0.0]), 1e-5, True, pts, np.ones(5, bool), region)
    assert pf.d_region < 2e-4 and pf.ok(criterion="region") and not pf.ok()
    corner = np.array([[0.009, 0.009, 0.0], [0.01, 0.01, 0.0]])  # only a corner carries the load
    pf = probe_fidelity(0.0, True, corner[0], 1e-5, True, pts, np.ones(5, bool), corner)
    assert pf.d_region > 3e-3 and not pf.ok(criterion="region")
