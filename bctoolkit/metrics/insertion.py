"""Insertion outcome as a metric type (filled by the world simulator's ``insert``)."""

from __future__ import annotations

from dataclasses import asdict, dataclass


@dataclass(frozen=True)
class InsertionResult:
    """success: the peg reached the target depth within the time limit without exceeding the
    force limit; final_depth: peg-tip depth below the block top [m]; max_lateral_force [N];
    max_force [N]; duration [s] of simulated time; reason: a short word on the outcome."""

    success: bool
    final_depth: float
    max_lateral_force: float
    max_force: float = 0.0
    duration: float = 0.0
    reason: str = ""

    def to_dict(self) -> dict:
        return asdict(self)
