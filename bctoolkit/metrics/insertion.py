"""Insertion outcome as a metric type (filled by the world simulator's ``insert``) and the
geometric test of a successful insertion: the peg inside the pocket, at depth.

Frames: O the TRUE hole frame (top face, pocket axis, z up; block z ∈ [-H, 0]); T the peg
tip frame (bottom face centre, z up the peg); profiles in T's and O's xy (m).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np
import shapely
from shapely.affinity import affine_transform

__all__ = ["InsertionResult", "insertion_outcome", "peg_outside_pocket"]


@dataclass(frozen=True)
class InsertionResult:
    """success: the peg is inside the pocket at depth (see :func:`insertion_outcome`) within the
    time limit without exceeding the force limit; final_depth: peg-tip depth below the TRUE
    block top [m]; max_lateral_force [N]; max_force [N]; duration [s] of simulated time;
    reason: ``success``, ``outside_pocket``, ``below_floor``, ``shallow``, ``force_limit`` or
    ``time_limit``."""

    success: bool
    final_depth: float
    max_lateral_force: float
    max_force: float = 0.0
    duration: float = 0.0
    reason: str = ""

    def to_dict(self) -> dict:
        return asdict(self)


def peg_outside_pocket(peg_profile, pocket_profile, X_OT: np.ndarray, tolerance: float) -> bool:
    """True when the peg's bottom face (``peg_profile`` placed at the planar pose of X_OT (4, 4),
    tip in the hole frame O) is not covered by ``pocket_profile`` grown by ``tolerance`` [m]."""
    X = np.asarray(X_OT, dtype=np.float64)
    yaw = float(np.arctan2(X[1, 0], X[0, 0]))
    c, s = np.cos(yaw), np.sin(yaw)
    face = affine_transform(peg_profile, [c, -s, s, c, float(X[0, 3]), float(X[1, 3])])
    pocket = pocket_profile.buffer(tolerance, join_style="mitre") if tolerance > 0 \
        else pocket_profile
    return not shapely.covers(pocket, face)


def insertion_outcome(geometry, X_OT: np.ndarray, depth_fraction: float,
                      tolerance: float) -> str:
    """``success`` when the peg tip (pose X_OT (4, 4) in the TRUE hole frame O) is at least
    ``depth_fraction`` × pocket depth below the top face, not below the pocket floor by more
    than ``tolerance`` [m], and its bottom face lies within the pocket profile grown by
    ``tolerance``; else ``shallow``, ``below_floor`` or ``outside_pocket``."""
    depth = -float(np.asarray(X_OT, dtype=np.float64)[2, 3])
    pocket_depth = float(geometry.pocket_depth)
    if depth < depth_fraction * pocket_depth:
        return "shallow"
    if peg_outside_pocket(geometry.peg_profile, geometry.pocket_profile, X_OT, tolerance):
        return "outside_pocket"
    if depth > pocket_depth + tolerance:
        return "below_floor"
    return "success"
