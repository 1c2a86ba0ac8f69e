"""Sanity test of the fake plugins (registered by ``tests/conftest.py``) that the
experiment-runner tests run on."""

from __future__ import annotations

import numpy as np
from conftest import fake_episode

from bctoolkit.core.config import EpisodeConfig, build, validate
from bctoolkit.core.task import TaskModel


def test_fake_world_reads_truth():
    cfg = validate(EpisodeConfig, fake_episode())
    task = TaskModel.from_config(cfg.scenario)
    w = build("adapter", cfg.scenario.world, cfg.scenario, task, np.random.default_rng(0))
    np.testing.assert_allclose(w.ground_truth(), [0.551, -0.002, 0.4])
    assert w.insert(w.ground_truth()).success
    assert not w.insert(w.ground_truth() + [0.003, 0, 0]).success
