"""The robot's model file: the iiwa14 SDF that the simulated world and the bag adapter's
forward kinematics both load (a path, no simulation: modules on the estimators' side may read
recordings without reaching the world)."""

from __future__ import annotations

from pathlib import Path

__all__ = ["MODEL_SDF"]

MODEL_SDF = Path(__file__).resolve().parent / "iiwa" / "models" / "iiwa14.sdf"
