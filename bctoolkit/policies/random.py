"""Random probing: uniform over the candidate set A_dip."""

from __future__ import annotations

from typing import Literal

from bctoolkit.core.errors import ConfigError
from bctoolkit.core.registry import register
from bctoolkit.policies.base import PolicyConfig, ProbePolicy

__all__ = ["RandomPolicy"]


@register("policy", "random")
class RandomPolicy(ProbePolicy):
    """a ~ Uniform(A_dip)."""

    class Config(PolicyConfig):
        kind: Literal["random"] = "random"

    def select(self, belief, candidates, rng):
        if not candidates:
            raise ConfigError("random policy: empty candidate set; see policy.candidates")
        return candidates[int(rng.integers(len(candidates)))]
