"""Contact wrenches: the centre of pressure of a resultant wrench (known answers) and the
contacts on one body (resultant, centre of pressure, region)."""

import numpy as np

from bctoolkit.sim.contact.wrench import BodyContacts, centre_of_pressure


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


def test_body_contacts_resultant_centre_of_pressure_and_region():
    # two vertical point contacts (2 N and 6 N) and a patch whose own moment shifts its force
    p = np.array([[0.01, 0.0, 0.7], [-0.01, 0.0, 0.7], [0.0, 0.0, 0.7]])
    f = np.array([[0.0, 0.0, 2.0], [0.0, 0.0, 6.0], [0.0, 0.0, 2.0]])
    tau = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.002, 0.0, 0.0]])  # y = +1 mm on patch 3
    surfaces = ([p[0]], [p[1]], [p[2] + [0.001, 0, 0], p[2] - [0.001, 0, 0]])
    contacts = BodyContacts(p, f, tau, surfaces)
    f_sum, M = contacts.resultant()
    np.testing.assert_allclose(f_sum, [0, 0, 10.0])
    np.testing.assert_allclose(M, np.cross(p, f).sum(0) + tau.sum(0), atol=1e-15)
    expected = [(2 * 0.01 - 6 * 0.01) / 10, 2 * 0.001 / 10, 0.7]
    np.testing.assert_allclose(contacts.centre_of_pressure(), expected, atol=1e-12)
    assert contacts.region().shape == (4, 3)
    assert contacts.region(min_force=3.0).shape == (1, 3)  # only the 6 N contact
    none = BodyContacts(np.zeros((0, 3)), np.zeros((0, 3)), np.zeros((0, 3)), ())
    assert none.centre_of_pressure() is None and none.region().shape == (0, 3)
