"""Contact must not flip a correct vision mode: a recorded tuning-set episode (Arch, pose seed 7
pose 0, seed 100, realistic world with the hand-eye error at 2× nominal) in which the paper's
SIR without the hand-eye offset had the true yaw mode heaviest after vision and the 180° mode
heaviest after six probes. The stream is replayed through the estimator's public API.

The vision frames see the part through a hand-eye error, so the vision posterior sits ≈ 6.7 mm
from the truth; at that position the probes favour a wrong yaw mode, at the truth they do not.
The offset nuisance Δ (``vision_offset``) lets the pose move to where the probes agree while Δ
absorbs the vision shift (see tests/data/README.md for the fixture).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml

from bctoolkit.core.config import ScenarioConfig, build
from bctoolkit.core.modes import mode_stats
from bctoolkit.core.task import TaskModel
from bctoolkit.experiments.summary import seed_streams
from bctoolkit.sim.replay import read_recording

FIXTURE = Path(__file__).parent / "data" / "arch_handeye2x_flip.h5"
OLD = {"sampler": "sir", "vision_offset": False}  # the paper's SIR, no hand-eye offset
PROBES = 6


def recorded():
    rec = read_recording(FIXTURE)
    task = TaskModel.from_config(ScenarioConfig(**yaml.safe_load(rec["attrs"]["scenario_yaml"])))
    depth = [o for k, o in rec["events"] if k == "depth"]
    probes = [o for k, o in rec["events"] if k == "probe"][:PROBES]
    return task, rec["ground_truth"], depth, probes


def replay(settings: dict, rng: np.random.Generator) -> list[dict]:
    """The truth's mode statistics after each update (3 frames, then the probes)."""
    task, truth, depth, probes = recorded()
    est = build("estimator", {"kind": "smc", "num_particles": 1000, "mh_sweeps": 5,
                              **settings}, task)
    est.reset(task.bounds, rng)
    out = []
    for obs in depth + probes:
        est.update(obs)
        b = est.belief()
        out.append(mode_stats(b.poses, b.weights, int(task.geometry.symmetry_order), truth))
    return out


def episode_rng(seed: int = 100) -> np.random.Generator:
    """The estimator's stream of the recorded episode (seed 100)."""
    return seed_streams(seed)["estimator"]


def test_fixture_is_the_recorded_scenario():
    task, truth, depth, probes = recorded()
    assert type(task.geometry).__name__ == "ArchGeometry"
    assert len(depth) == 3 and len(probes) == PROBES
    assert FIXTURE.stat().st_size < 500_000


def test_default_estimator_keeps_the_true_mode_after_the_probes():
    steps = replay({}, episode_rng())
    assert all(s["true_mode_heaviest"] for s in steps[2:]), [
        (round(s["true_mode_mass"], 2), s["true_mode_heaviest"]) for s in steps]
    assert steps[-1]["true_mode_mass"] >= 0.4


def test_old_setting_flips_the_true_mode():
    """The recorded episode's own estimator: right after vision, wrong after the probes (so
    the test above can fail)."""
    steps = replay(OLD, episode_rng())
    assert steps[2]["true_mode_heaviest"]
    assert not steps[-1]["true_mode_heaviest"] and steps[-1]["true_mode_mass"] < 0.05


@pytest.mark.slow
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_default_estimator_keeps_the_true_mode_other_seeds(seed):
    steps = replay({}, np.random.default_rng(seed))
    assert all(s["true_mode_heaviest"] for s in steps[2:])


@pytest.mark.slow
def test_exact_sampler_without_the_offset_flips_too():
    """The cause is the model, not the SIR: the tempered sampler without the offset nuisance
    samples the same misspecified target and ends on a wrong mode as well."""
    steps = replay({"vision_offset": False}, episode_rng())
    assert not steps[-1]["true_mode_heaviest"] and steps[-1]["true_mode_mass"] < 0.05


def test_probes_do_not_tell_the_yaw_images_apart_at_the_truth():
    """The old vision posterior's heaviest mode sits > 4 mm from the truth. At the true position
    the six probes' summed log-likelihood of the truth and of its yaw images (±90°, 180°)
    differ by < 2; shifted by the vision's error a wrong image beats the true yaw by > 10 (the
    evidence for a wrong mode comes from the position error, not from the evidence's sign)."""
    from bctoolkit.core.modes import yaw_modes

    task, truth, depth, probes = recorded()
    est = build("estimator", {"kind": "smc", "num_particles": 1000, "mh_sweeps": 5, **OLD},
                task)
    est.reset(task.bounds, episode_rng())
    for obs in depth:
        est.update(obs)
    b = est.belief()
    heaviest = max(yaw_modes(b.poses, b.weights, 1).modes, key=lambda m: m.mass)
    shift = heaviest.mean[:2] - truth[:2]
    assert np.linalg.norm(shift) > 4e-3, shift
    lik = est.joint_likelihood
    imgs = np.array([truth + [0.0, 0.0, j] for j in (0.0, np.pi / 2, np.pi, -np.pi / 2)])
    shifted = imgs + np.array([shift[0], shift[1], 0.0])
    at_truth = sum(lik.log_likelihood(imgs, o, o.action) for o in probes)
    at_shift = sum(lik.log_likelihood(shifted, o, o.action) for o in probes)
    assert np.ptp(at_truth) < 2.0, at_truth
    assert np.max(at_shift) - at_shift[0] > 10.0, at_shift
