"""FoundationPose adapter: without a user installation it refuses with a clear, typed error
(it is never faked); it stays registered and listed so reports can mark it "not run"."""

from __future__ import annotations

import pytest
from conftest import make_baseline_task

from bctoolkit.core.errors import NotAvailableError


def test_foundationpose_refuses_without_installation(tmp_path):
    from bctoolkit.core.config import build
    from bctoolkit.core.registry import names
    from bctoolkit.estimators.foundationpose import FoundationPoseEstimator

    assert "foundationpose" in names("estimator")
    assert FoundationPoseEstimator.uses_contact is False
    assert FoundationPoseEstimator.available(str(tmp_path)) is False
    with pytest.raises(NotAvailableError) as e:
        build("estimator", {"kind": "foundationpose", "repo_path": str(tmp_path)},
              make_baseline_task())
    msg = str(e.value)
    assert "estimator 'foundationpose' is not available" in msg
    assert str(tmp_path) in msg and "estimater" in msg and "repo_path" in msg
