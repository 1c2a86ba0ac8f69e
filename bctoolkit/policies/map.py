"""MAP probing: probe the hypothesis of the belief's MAP state (``base.point_of``)."""

from __future__ import annotations

from typing import Literal

import numpy as np

from bctoolkit.core.pose import wrap_yaw
from bctoolkit.core.registry import register
from bctoolkit.policies.base import PolicyConfig, ProbePolicy, hypothesis_action, point_of

__all__ = ["MAPPolicy", "nearest_candidate"]


def nearest_candidate(action, candidates):
    """The candidate closest to ``action`` (metres plus radians, yaw wrapped)."""
    A = np.array([c.as_array() for c in candidates])
    d = A - action.as_array()
    d[:, 2] = wrap_yaw(d[:, 2])
    return candidates[int(np.argmin(np.sum(d * d, axis=1)))]


@register("policy", "map")
class MAPPolicy(ProbePolicy):
    """Probe the MAP state's hypothesis: a = relative(X_WR, x_MAP), x_MAP the unique particle
    with the most mass (duplicates merged) or a Gaussian's mean."""

    class Config(PolicyConfig):
        kind: Literal["map"] = "map"
        snap_to_candidates: bool = False  # return the nearest member of A_dip instead

    def select(self, belief, candidates, rng):
        a = hypothesis_action(self.task, point_of(belief, "map"))
        return nearest_candidate(a, candidates) if self.cfg.snap_to_candidates and candidates else a
