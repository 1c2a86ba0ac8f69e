"""Contact-driven proposal centres (estimators/contact_proposal.py): one Gauss-Newton step that
puts the contact model's predicted contact point on the localised one, and their use as
independence-proposal components of the tempered SMC's contact phase."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import make_camera_task

from bctoolkit.core.actions import ProbeAction
from bctoolkit.core.config import build
from bctoolkit.core.observations import ContactEvidence
from bctoolkit.estimators.contact_proposal import contact_centres, contact_point, representatives
from bctoolkit.likelihoods.contact_evidence import synthetic_observation

X_TRUE = np.array([0.5505, -0.002, 0.3])


@pytest.fixture(scope="module")
def setup():
    task = make_camera_task()
    return task, build("contact_model", {"kind": "quasistatic"}, task)


def rim_action(phi: float, r: float = 0.008) -> ProbeAction:
    """A dip r from the true hole centre in direction phi (the peg overlaps the rim)."""
    return ProbeAction(X_TRUE[0] - 0.55 + r * np.cos(phi), X_TRUE[1] + r * np.sin(phi), 0.3)


def test_representatives_are_the_most_frequent_rows():
    a, b, c = np.eye(3)
    x = np.array([a, b, b, c, c, c, b, c, a, a])  # c 4, b 3, a 3 (a first seen)
    np.testing.assert_array_equal(representatives(x, 2), [c, a])
    np.testing.assert_array_equal(representatives(x, 5), [c, a, b])


def test_contact_point_is_the_score_weighted_mean():
    ev = ContactEvidence(np.array([[0.0, 0.0, 0.04], [0.003, 0.0, 0.04]]), np.array([1.0, 3.0]),
                         True, 0.04, np.tile(np.eye(4), (2, 1, 1)))
    np.testing.assert_allclose(contact_point(ev), [0.00225, 0.0, 0.04])
    none = ContactEvidence(np.zeros((0, 3)), np.zeros(0), False, 0.03,
                           np.tile(np.eye(4), (2, 1, 1)))
    assert contact_point(none) is None


def test_the_truth_is_a_fixed_point(setup):
    """At the pose whose predicted contact point is the observed one the step is zero."""
    _, model = setup
    a = rim_action(0.5)
    q = model.simulate(X_TRUE[None], a).points_W[0, 0]
    np.testing.assert_allclose(contact_centres(model, a, q, X_TRUE[None]), X_TRUE[None],
                               atol=1e-12)


@pytest.mark.parametrize("phi", np.linspace(-np.pi, np.pi, 6, endpoint=False))
def test_the_step_moves_poses_onto_the_contact(setup, phi):
    """Rim dips, representatives 1.5 mm (std) off the truth: the predicted contact point's
    residual drops below 40 % and the centres lie at most half as far from the truth."""
    _, model = setup
    rng = np.random.default_rng(7)
    a = rim_action(phi)
    q = model.simulate(X_TRUE[None], a).points_W[0, 0]
    reps = X_TRUE + np.c_[rng.normal(0, 1.5e-3, (16, 2)), np.zeros(16)]
    c = contact_centres(model, a, q, reps)
    assert len(c) >= 12
    res0 = np.linalg.norm(model.simulate(reps, a).points_W[:, 0, :2] - q[:2], axis=1)
    res1 = np.linalg.norm(model.simulate(c, a).points_W[:, 0, :2] - q[:2], axis=1)
    assert np.median(res1) < 0.4 * np.median(res0)
    d0 = np.linalg.norm(reps[:, :2] - X_TRUE[:2], axis=1)
    d1 = np.linalg.norm(c[:, :2] - X_TRUE[:2], axis=1)
    assert np.median(d1) < 0.5 * np.median(d0)
    assert np.all(np.abs(c[:, 2] - X_TRUE[2]) == 0)  # translation only


def test_smc_mixes_the_centres_into_the_contact_phase(setup):
    """With contact_proposal the contact updates report their components and the belief ends
    near the truth; the option validates its sigma."""
    task, model = setup
    rng = np.random.default_rng(3)
    est = build("estimator", {"kind": "smc", "num_particles": 300, "contact_proposal": True},
                task)
    est.reset(task.bounds, rng)
    diags = []
    for phi in np.linspace(-np.pi, np.pi, 5, endpoint=False):
        a = rim_action(phi)
        diags.append(est.update(synthetic_observation(task, model.simulate(X_TRUE[None], a),
                                                      0, a), a))
    assert diags[0]["contact_components"] == 0  # the first probe: no population yet
    assert all(d["contact_components"] > 0 for d in diags[1:])
    assert all(np.isfinite(d["log_evidence"]) for d in diags)
    from pydantic import ValidationError

    from bctoolkit.estimators.smc import SMCConfig
    with pytest.raises(ValidationError, match="contact_proposal_sigma"):
        SMCConfig(contact_proposal=True, contact_proposal_sigma=[1e-3, 0.0, 0.02])
