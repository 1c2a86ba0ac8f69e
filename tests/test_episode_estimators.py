"""Every registered estimator runs one reduced episode through the same runner on the Drake
iiwa world (1 depth frame, 1 probe for contact estimators); those that cannot run here
(FoundationPose without CUDA) must refuse with NotAvailableError, never fake a result."""

from __future__ import annotations

import math

import numpy as np
import pytest

from bctoolkit.core import registry
from bctoolkit.core.config import EpisodeConfig, validate
from bctoolkit.core.errors import NotAvailableError
from bctoolkit.experiments.episode import run_episode
from bctoolkit.experiments.summary import SUMMARY_KEYS

REFUSE_HERE = {"foundationpose"}  # needs CUDA + weights from no package registry


def reduced(estimator: str) -> EpisodeConfig:
    cls = registry.get("estimator", estimator)
    est: dict = {"kind": estimator}
    fields = getattr(getattr(cls, "Config", None), "model_fields", {})
    if "num_particles" in fields:
        est["num_particles"] = 200
    if "mh_sweeps" in fields:
        est["mh_sweeps"] = 2
    return validate(EpisodeConfig, {
        "seed": 3, "name": f"reduced-{estimator}",
        "scenario": {"geometry": {"kind": "rectangle_teeth"}, "hole_pose": [0.552, 0.003, 0.4],
                     "world": {"kind": "drake_iiwa"}},
        "estimator": est, "policy": {"kind": "map"},
        "vision": {"frames": 1}, "budget": {"probes": 1}, "insert": True,
    })


def _package_estimators() -> list[str]:
    """The estimators this package ships (not the test fakes registered by conftest)."""
    return [n for n in registry.names("estimator")
            if registry.get("estimator", n).__module__.startswith("bctoolkit.")]


@pytest.mark.parametrize("estimator", _package_estimators())
def test_reduced_episode_every_estimator(estimator, tmp_path):
    cfg = reduced(estimator)
    if estimator in REFUSE_HERE:
        with pytest.raises(NotAvailableError):
            run_episode(cfg, tmp_path, figures=False)
        return
    res = run_episode(cfg, tmp_path, figures=False, record=True)
    s = res.summary
    for k in SUMMARY_KEYS:
        assert k in s
    assert s["estimator"] == estimator
    for k in ("add_s_m", "pos_err_m", "rot_err_rad", "rot_err_sym_rad"):
        assert s[k] is not None and math.isfinite(s[k]) and s[k] >= 0
    assert s["rot_err_sym_rad"] <= s["rot_err_rad"] + 1e-12
    assert s["num_probes"] in (0, 1)
    phases = [st["phase"] for st in res.steps]
    assert phases[:2] == ["prior", "vision"] and len(phases) == 2 + s["num_probes"]
    assert isinstance(s["inserted"], bool)
    np.testing.assert_allclose(s["hole_pose"], [0.552, 0.003, 0.4])
    # the recording replays the same observations for this episode
    assert (tmp_path / "recording.h5").is_file()
