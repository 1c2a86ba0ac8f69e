"""Contact models vs the Drake iiwa world: stop heights within 0.5 mm, F/T-localised contacts
within 1 mm of the predicted contact patch (the full distribution is in bench/contact.py)."""

import numpy as np
import pytest

from bctoolkit.core.actions import ProbeAction
from bctoolkit.core.config import ScenarioConfig, build
from bctoolkit.core.pose import compose, relative
from bctoolkit.core.task import TaskModel
from bctoolkit.likelihoods.contact import patch_log_likelihood
from bctoolkit.likelihoods.contact_evidence import extract_evidence
from bctoolkit.metrics.contact import probe_fidelity


def world_probes(offsets, models=("quasistatic",), seed=0, hole=(0.552, -0.003, 0.4)):
    sc = ScenarioConfig(hole_pose=list(hole))
    task = TaskModel.from_config(sc)
    world = build("adapter", sc.world, sc, task, np.random.default_rng(seed))
    try:
        x = world.ground_truth()[None]
        ms = {m: build("contact_model", {"kind": m}, task) for m in models}
        a_true = relative(task.reference, x[0])
        rows = []
        for off in offsets:
            a = ProbeAction.from_array(compose(a_true, np.asarray(off, float)))
            obs = world.probe(a)
            ev = extract_evidence(obs, task)
            tr = world.last_probe_truth
            cop = tr["contact_cop_W"][0] if len(tr["contact_cop_W"]) else None
            for m, model in ms.items():
                pred = model.simulate(x, a)
                truth = probe_fidelity(float(obs.X_WT[-1, 2, 3]), obs.in_contact, cop,
                                       float(pred.stop_z[0]), bool(pred.in_contact[0]),
                                       pred.points_W[0], pred.mask[0], tr["contact_region_W"])
                dz = abs(float(pred.stop_z[0]) - float(obs.X_WT[-1, 2, 3]))
                if ev.in_contact and pred.in_contact[0]:
                    d2 = -patch_log_likelihood(pred.points_W, pred.mask, pred.in_contact,
                                               ev.points_W[None],
                                               np.ones((1, len(ev.points_W)), bool),
                                               np.array([True]), np.sqrt(0.5), 1.0)[0, 0]
                    dp = float(np.sqrt(d2))
                else:
                    dp = 0.0 if ev.in_contact == pred.in_contact[0] else np.inf
                rows.append((m, dz, dp, ev.in_contact, truth))
        return rows
    finally:
        world.close()


def test_world_truth_criterion_on_pocket_rim_and_top_probes():
    """The bench's criterion against the world's own contacts (stop height, guard verdict,
    centre of pressure and contact region) on a pocket, a rim-strip and a top-face probe."""
    sc = ScenarioConfig(hole_pose=[0.552, -0.003, 0.4])
    task = TaskModel.from_config(sc)
    world = build("adapter", sc.world, sc, task, np.random.default_rng(0))
    try:
        x = world.ground_truth()[None]
        qs = build("contact_model", {"kind": "quasistatic"}, task)
        a_true = relative(task.reference, x[0])
        seen = []
        for off in [(0.0, 0.0, 0.0), (0.003, 0.0, 0.0), (-0.002, 0.004, 0.3)]:
            a = ProbeAction.from_array(compose(a_true, np.asarray(off, float)))
            obs = world.probe(a)
            tr = world.last_probe_truth
            pred = qs.simulate(x, a)
            cop = tr["contact_cop_W"][0] if len(tr["contact_cop_W"]) else None
            pf = probe_fidelity(float(obs.X_WT[-1, 2, 3]), obs.in_contact, cop,
                                float(pred.stop_z[0]), bool(pred.in_contact[0]), pred.points_W[0],
                                pred.mask[0], tr["contact_region_W"])
            seen.append(pf.world_contact)
            assert pf.ok(criterion="patch") and pf.ok(criterion="region"), (off, pf)
        assert seen == [False, True, True]
    finally:
        world.close()


def test_quasistatic_matches_the_world_on_pocket_rim_and_top_probes():
    rows = world_probes([(0.0, 0.0, 0.0), (0.003, 0.0, 0.0), (-0.002, 0.004, 0.3)])
    assert [r[3] for r in rows] == [False, True, True]
    for m, dz, dp, _, _ in rows:
        assert dz < 5e-4, (m, dz)
        assert dp < 1e-3, (m, dp)


@pytest.mark.slow
def test_fidelity_on_random_probes_both_models():
    rng = np.random.default_rng(5)
    offs = [(0, 0, 0)] + [tuple(np.r_[rng.uniform(-0.005, 0.005, 2), rng.uniform(-0.3, 0.3)])
                          for _ in range(15)]
    rows = world_probes(offs, models=("quasistatic", "drake"), seed=3)
    for m in ("quasistatic", "drake"):
        r = [v for v in rows if v[0] == m]
        ok = np.mean([(dz < 5e-4) and (dp < 1e-3) for _, dz, dp, _, _ in r])
        assert ok >= 0.9, (m, ok)
        # the acceptance criterion against the world's own contacts (as in bench/contact.py)
        region = np.mean([t.ok(criterion="region") for *_, t in r])
        cop = np.mean([t.ok(criterion="cop") for *_, t in r])
        assert region >= 15 / 16 and cop >= 15 / 16, (m, region, cop)
