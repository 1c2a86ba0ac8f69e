"""MAP probing: probe the highest-weight particle's hypothesis."""

from __future__ import annotations

from typing import Literal

import numpy as np

from bctoolkit.core.registry import register
from bctoolkit.policies.base import PolicyConfig, ProbePolicy, hypothesis_action, point_of

__all__ = ["MAPPolicy", "nearest_candidate"]


def nearest_candidate(action, candidates):
    """The candidate closest to ``action`` (metres plus radians, yaw wrapped)."""
    from bctoolkit.core.pose import wrap_yaw

    A = np.array([c.as_array() for c in candidates])
    d = A - action.as_array()
    d[:, 2] = wrap_yaw(d[:, 2])
    return candidates[int(np.argmin(np.sum(d * d, axis=1)))]


@register("policy", "map")
class MAPPolicy(ProbePolicy):
    """Probe the MAP particle's hypothesis: a = relative(X_WR, argmax_i w_i x_i)."""

    class Config(PolicyConfig):
        kind: Literal["map"] = "map"
        snap_to_candidates: bool = False  # return the nearest member of A_dip instead

    def select(self, belief, candidates, rng):
        a = hypothesis_action(self.task, point_of(belief, "map"))
        return nearest_candidate(a, candidates) if self.cfg.snap_to_candidates and candidates else a
