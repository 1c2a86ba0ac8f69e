"""What every estimator knows about the task: the *nominal* model (geometry, prior support,
camera intrinsics and hand-eye mount, probe settings). The world (``RobotAdapter``) may
differ from it (calibration error, friction, compliance); only the experiment runner sees
the ground truth.

World frame W: z up, table top at z = 0. The hole block stands on the table, so the hole
frame O (top face, pocket axis) is at height ``hole_z = geometry.block_height``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from bctoolkit.core.actions import PoseBounds, ProbeAction
from bctoolkit.core.observations import CameraIntrinsics
from bctoolkit.core.pose import to_se3

__all__ = ["TaskModel", "look_at"]


def look_at(p_from, p_to, x_hint=(1.0, 0.0, 0.0)) -> np.ndarray:
    """Rotation of a camera frame (z forward, x right, y down) at ``p_from`` looking at
    ``p_to``, with its x-axis as close as possible to ``x_hint``."""
    z = np.asarray(p_to, float) - np.asarray(p_from, float)
    z /= np.linalg.norm(z)
    x = np.asarray(x_hint, float) - np.dot(x_hint, z) * z
    if np.linalg.norm(x) < 1e-9:
        x = np.array([0.0, 1.0, 0.0]) - z[1] * z
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    return np.stack([x, y, z], axis=1)


@dataclass(frozen=True)
class TaskModel:
    geometry: Any  # a geometry plugin instance (see bctoolkit.geometry)
    bounds: PoseBounds
    intrinsics: CameraIntrinsics
    X_TC: np.ndarray  # nominal camera pose in the tool frame (4, 4)
    reference: np.ndarray  # probe reference X_WR, planar (3,)
    approach_height: float  # m above the block top where a dip starts (tool tip)
    max_displacement: float  # m of descent
    force_threshold: float  # N
    speed: float  # m/s
    observe_height: float  # tool-tip height above the block top in the vision phase, m
    contact_speed: float | None = None  # m/s near the nominal landing heights (None: speed)
    contact_band: float = 0.002  # m above a landing height, see :meth:`descent_schedule`
    contact_band_below: float = 0.0005  # m below it

    @classmethod
    def from_config(cls, scenario, geometry=None) -> TaskModel:
        """Build from a :class:`~bctoolkit.core.config.ScenarioConfig` (geometry built if not
        given)."""
        from bctoolkit.core.config import build

        geom = geometry if geometry is not None else build("geometry", scenario.geometry)
        bounds = scenario.bounds.to_bounds()
        cam = scenario.camera
        X_TC = np.eye(4)
        X_TC[:3, 3] = cam.p_TC
        X_TC[:3, :3] = look_at(cam.p_TC, cam.look_at_T)
        ref = np.asarray(scenario.probe.reference if scenario.probe.reference is not None
                         else bounds.center, dtype=np.float64)
        return cls(geom, bounds, cam.intrinsics(), X_TC, ref,
                   scenario.probe.approach_height, scenario.probe.max_displacement,
                   scenario.probe.force_threshold, scenario.probe.speed, cam.observe_height,
                   scenario.probe.contact_speed, scenario.probe.contact_band,
                   scenario.probe.contact_band_below)

    @property
    def hole_z(self) -> float:
        """Height [m] of the hole frame O (block top face) in world."""
        return float(self.geometry.block_height)

    def X_WO(self, poses) -> np.ndarray:
        """Hole poses (N, 4, 4) in world for planar hypotheses (N, 3)."""
        return to_se3(np.asarray(poses, dtype=np.float64), self.hole_z)

    def observe_X_WT(self) -> np.ndarray:
        """Tool pose during the vision phase: above the reference, tip at observe_height."""
        return to_se3(self.reference, self.hole_z + self.observe_height)

    def observe_X_WC(self) -> np.ndarray:
        """Nominal camera pose during the vision phase."""
        return self.observe_X_WT() @ self.X_TC

    def probe_tool_pose(self, action: ProbeAction) -> np.ndarray:
        """Planar tool pose X_WR ∘ a (3,) of a probe."""
        return action.tool_pose(self.reference)

    def descent_schedule(self, travel: float, free_speed: float | None = None,
                         brake_distance: float = 0.0, brake_after: float = 0.0
                         ) -> list[tuple[float, float, float]]:
        """Speed profile of a guarded dip as pieces (d0, d1, v): descent d [m] below the start
        (tip at ``approach_height`` above the block top) from d0 to d1 at v [m/s], covering
        [0, travel]. ``contact_speed`` applies from ``contact_band`` above each nominal landing
        height the peg can reach (block top down to the rim chamfer, pocket floor, table) to
        ``contact_band_below`` below it; ``free_speed`` (default ``speed``) elsewhere, except the
        last ``brake_distance`` before each slow band and the first ``brake_after`` after one,
        at ``speed``. The heights are nominal (pose-independent)."""
        v_free = float(self.speed if free_speed is None else free_speed)
        if self.contact_speed is None:
            return [(0.0, float(travel), v_free)]
        if self.contact_speed == v_free == self.speed:
            return [(0.0, float(travel), v_free)]
        out, d = [], 0.0
        for lo, hi in self._slow_bands(travel):
            if lo > d:
                out += _free_pieces(d, lo, v_free, float(self.speed), brake_distance,
                                    brake_after if d > 0 else 0.0)
            out.append((lo, hi, float(self.contact_speed)))
            d = hi
        if d < travel:
            out += _free_pieces(d, float(travel), v_free, float(self.speed), 0.0,
                                brake_after if d > 0 else 0.0)
        return out

    def _slow_bands(self, travel: float) -> list[tuple[float, float]]:
        """The descent intervals [m] of :meth:`descent_schedule` at ``contact_speed``."""
        g, h = self.geometry, self.approach_height
        b, bb = self.contact_band, self.contact_band_below
        c = float(g.chamfer)
        levels = [(h, h + c), (h + float(g.pocket_depth),) * 2, (h + float(g.block_height),) * 2]
        slow = []
        for top, bottom in levels:
            lo, hi = max(0.0, top - b), min(float(travel), bottom + bb)
            if lo < hi:
                if slow and lo <= slow[-1][1]:
                    slow[-1] = (slow[-1][0], max(slow[-1][1], hi))
                else:
                    slow.append((lo, hi))
        return slow

    def probe_start_X_WT(self, action: ProbeAction) -> np.ndarray:
        """Tool pose (4, 4) at the start of the guarded dip."""
        return to_se3(self.probe_tool_pose(action), self.hole_z + self.approach_height)


def _free_pieces(d0: float, d1: float, v_free: float, v_brake: float, before: float,
                 after: float) -> list:
    """A free piece [d0, d1] of the descent: ``v_free``, its first ``after`` and last ``before``
    [m] at ``v_brake`` (the whole piece when they cover it)."""
    if v_free == v_brake or (before <= 0 and after <= 0):
        return [(d0, d1, v_free)]
    a, b = min(d0 + max(after, 0.0), d1), max(d0, d1 - max(before, 0.0))
    if a >= b:
        return [(d0, d1, v_brake)]
    pieces = [(d0, a, v_brake)] if a > d0 else []
    pieces.append((a, b, v_free))
    return pieces + ([(b, d1, v_brake)] if d1 > b else [])
