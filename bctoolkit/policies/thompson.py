"""Thompson sampling: probe the hypothesis of a particle drawn by weight."""

from __future__ import annotations

from typing import Literal

from bctoolkit.core.registry import register
from bctoolkit.policies.base import PolicyConfig, ProbePolicy, hypothesis_action
from bctoolkit.policies.map import nearest_candidate

__all__ = ["ThompsonPolicy"]


@register("policy", "thompson")
class ThompsonPolicy(ProbePolicy):
    """Draw x ~ b_k (by weight) and probe it: a = relative(X_WR, x)."""

    class Config(PolicyConfig):
        kind: Literal["thompson"] = "thompson"
        snap_to_candidates: bool = False

    def select(self, belief, candidates, rng):
        a = hypothesis_action(self.task, belief.sample(1, rng)[0])
        return nearest_candidate(a, candidates) if self.cfg.snap_to_candidates and candidates else a
